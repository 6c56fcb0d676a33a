"""The compiled closed loop (numba, optional extra ``fast``): the machine's closed forms and the
cylinders' moment arms generated as scalar code, jitted, stepped with RK4 (:mod:`.codegen`), and
the soil models on scalars (:mod:`.soil`)."""
