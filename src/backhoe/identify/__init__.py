"""Identification of a machine's inertial and friction parameters from its logs.

The dynamics are linear in the links' standard inertial parameters (mass, first moments,
inertia about the link frame's origin) and in the joint or cylinder friction coefficients, so
tau = Y(q, qd, qdd) pi (Atkeson, An and Hollerbach 1986; Gautier and Khalil 1990 for the base
parameters; Wensing, Kim and Slotine 2017 for physical consistency; Tafazoli, Lawrence and
Salcudean 1999 for excavator arms).
"""
