"""Unit constants, in one place (names say what one unit is in SI)."""

KN = 1e3  # N per kN: the force unit of the assembled problem
KJ = 1e3  # J per kJ: its energy unit (kN m)
KWH_J = 3.6e6  # J per kWh
KMH = 1 / 3.6  # m/s per km/h
