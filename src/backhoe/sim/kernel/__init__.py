"""The compiled closed loop (numba, optional extra ``fast``): the machine's closed forms and the
cylinders' moment arms generated as scalar code, jitted, stepped with RK4 (:mod:`.codegen`), and
the soil models on scalars (:mod:`.soil`).

Importing :mod:`.codegen` imports numba (about 0.8 s), so :func:`available` asks only whether
numba is installed, and the compiled runner imports the kernel when a run uses it.
"""

from importlib.util import find_spec

__all__ = ["available"]


def available() -> bool:
    """Whether numba is installed (the kernel can be built), without importing it."""
    return find_spec("numba") is not None
