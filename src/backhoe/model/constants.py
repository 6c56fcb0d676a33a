"""Physical constants, one home each (SI units)."""

__all__ = ["STANDARD_GRAVITY"]

# m/s^2: standard acceleration of gravity, g_n = 9.80665 m/s^2 exactly (3rd CGPM, 1901; NIST
# SP 330, 2019). It turns a unit weight [N/m^3] into a density [kg/m^3] and kilogram-force into newtons;
# a machine's own gravity vector is given in its file.
STANDARD_GRAVITY = 9.80665
