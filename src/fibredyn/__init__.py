"""fibredyn: explicit-dynamics 3D finite-element simulation of nanofibre networks.

Units everywhere: µm, µs, µg, so force in mN, stress in GPa, energy in nJ
(see :mod:`fibredyn.units`).
"""

__version__ = "0.1.0"
