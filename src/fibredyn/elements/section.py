"""Cross-section integration rule for a solid circular section.

Points are placed on ``n_rings`` Gauss–Legendre radii (weight ρ dρ) times
``n_angles`` equally spaced angles (offset by half a step), in coordinates scaled by
the section radius: a point ``(y, z)`` with ``y² + z² < 1`` stands for the material
point ``(r·y, r·z)`` of the section, and its weight ``w`` (sum π) for the area
``r²·w``. The rule integrates A and I exactly; the fully plastic moment
``∫|z| dA`` is integrated with a relative error of 2.6 % (8 angles), 1.2 % (12) and
0.65 % (16), independent of the number of rings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CircularSection:
    """Section quadrature for solid circular fibres.

    Parameters
    ----------
    n_rings : int
        Radial Gauss points (≥ 1). More rings resolve the elastic–plastic front.
    n_angles : int
        Angular points per ring (≥ 4).
    shear_factor : float
        Timoshenko shear correction factor; ``None`` gives the circular-section value
        ``6(1+ν)/(7+6ν)`` (Cowper 1966) per material.
    """

    n_rings: int = 3
    n_angles: int = 12
    shear_factor: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.n_rings, int) or self.n_rings < 1 or self.n_rings > 10:
            raise ValueError(f"section.n_rings = {self.n_rings!r}: must be an integer 1..10")
        if not isinstance(self.n_angles, int) or self.n_angles < 4 or self.n_angles > 64:
            raise ValueError(f"section.n_angles = {self.n_angles!r}: must be an integer 4..64")
        if self.shear_factor is not None and not (0.0 < self.shear_factor <= 1.0):
            raise ValueError(f"section.shear_factor = {self.shear_factor!r}: must be in (0, 1]")

    @property
    def n_points(self) -> int:
        return self.n_rings * self.n_angles

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, z, w)``: (Q,) float64 unit-radius coordinates and weights (sum π)."""
        xi, wi = np.polynomial.legendre.leggauss(self.n_rings)
        rho = 0.5 * (xi + 1.0)
        wr = 0.5 * wi * rho
        th = 2.0 * np.pi * (np.arange(self.n_angles) + 0.5) / self.n_angles
        y = (rho[:, None] * np.cos(th)[None, :]).ravel()
        z = (rho[:, None] * np.sin(th)[None, :]).ravel()
        w = (wr[:, None] * np.full(self.n_angles, 2.0 * np.pi / self.n_angles)[None, :]).ravel()
        return (np.ascontiguousarray(y), np.ascontiguousarray(z), np.ascontiguousarray(w))


def cowper_shear_factor(nu: float) -> float:
    """Shear correction factor of a solid circle, 6(1+ν)/(7+6ν) (Cowper, J. Appl. Mech. 1966)."""
    return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
