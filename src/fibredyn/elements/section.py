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

import functools
from typing import Annotated

import numpy as np
from pydantic import Field

from ..schema import Section


class CircularSection(Section):
    """Section quadrature for solid circular fibres (the ``[section]`` table).

    Parameters
    ----------
    n_rings : int
        Radial Gauss points (1..10). More rings resolve the elastic–plastic front.
    n_angles : int
        Angular points per ring (4..64).
    shear_factor : float
        Timoshenko shear correction factor in (0, 1]; ``None`` gives the
        circular-section value ``6(1+ν)/(7+6ν)`` (Cowper 1966) per material.
    """

    table = "section"

    n_rings: Annotated[int, Field(ge=1, le=10)] = Field(default=3,
                                                         description="radial Gauss points")
    n_angles: Annotated[int, Field(ge=4, le=64)] = Field(
        default=12, description="angular points per ring")
    shear_factor: Annotated[float, Field(gt=0, le=1)] | None = Field(
        default=None,
        description="Timoshenko shear factor (\"none\" = Cowper's 6(1+ν)/(7+6ν))",
        json_schema_extra={"example": 0.9})

    def to_section(self) -> CircularSection:
        """The record itself (the configuration's ``section`` is this class)."""
        return self

    @property
    def n_points(self) -> int:
        return self.n_rings * self.n_angles

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(y, z, w)``: (Q,) float64 unit-radius coordinates and weights (sum π)
        (copies of the rule, computed once per ``(n_rings, n_angles)``: every
        sub-model of a deposition asks for it)."""
        y, z, w = _rule(self.n_rings, self.n_angles)
        return y.copy(), z.copy(), w.copy()


@functools.lru_cache(maxsize=16)
def _rule(n_rings: int, n_angles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`CircularSection.points` of ``n_rings`` × ``n_angles`` (read only)."""
    xi, wi = np.polynomial.legendre.leggauss(n_rings)
    rho = 0.5 * (xi + 1.0)
    wr = 0.5 * wi * rho
    th = 2.0 * np.pi * (np.arange(n_angles) + 0.5) / n_angles
    y = (rho[:, None] * np.cos(th)[None, :]).ravel()
    z = (rho[:, None] * np.sin(th)[None, :]).ravel()
    w = (wr[:, None] * np.full(n_angles, 2.0 * np.pi / n_angles)[None, :]).ravel()
    out = (np.ascontiguousarray(y), np.ascontiguousarray(z), np.ascontiguousarray(w))
    for a in out:
        a.flags.writeable = False
    return out


def cowper_shear_factor(nu: float) -> float:
    """Shear correction factor of a solid circle, 6(1+ν)/(7+6ν) (Cowper, J. Appl. Mech. 1966)."""
    return 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
