"""1D rate-independent plasticity with piecewise-linear isotropic hardening (Numba).

Material arrays (see :func:`fibredyn.materials.material_arrays`):
``props[m] = [E, ν, ρ, G, α_f]`` (GPa, –, µg/µm³, GPa, –) and a yield table
``table[m, :ntab[m]] = (α_k, σ_k)``: yield stress σ_k (GPa) at equivalent plastic
strain α_k, linear in between and continued with the last slope beyond the last
point (a one-point table is perfectly plastic).

Return mapping (Simo & Hughes, *Computational Inelasticity*, 1998, Box 1.4,
extended to a piecewise-linear hardening law by walking the segments):
trial σ* = E(ε − ε_p); if |σ*| > σ_y(α), find Δγ ≥ 0 with
|σ*| − EΔγ = σ_y(α + Δγ), then σ = σ* − EΔγ·sign σ*, ε_p += Δγ·sign σ*, α += Δγ.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def yield_stress(table: np.ndarray, n: int, alpha: float) -> float:
    """σ_y(α) from a (K, 2) table with ``n`` valid rows."""
    if n == 1:
        return table[0, 1]
    k = 0
    while k < n - 2 and alpha >= table[k + 1, 0]:
        k += 1
    a0 = table[k, 0]
    s0 = table[k, 1]
    da = table[k + 1, 0] - a0
    slope = (table[k + 1, 1] - s0) / da if da > 0.0 else 0.0
    return s0 + slope * (alpha - a0)


@njit(cache=True, inline="always")
def return_map(E: float, table: np.ndarray, n: int, eps: float, ep: float, alpha: float):
    """Return ``(σ, ε_p, α, Δγ)`` for total strain ``eps`` at one material point."""
    sig = E * (eps - ep)
    a = abs(sig)
    sy = yield_stress(table, n, alpha)
    if a <= sy:
        return sig, ep, alpha, 0.0
    sgn = 1.0 if sig > 0.0 else -1.0
    if n == 1:
        dg = (a - sy) / E
        return sgn * sy, ep + sgn * dg, alpha + dg, dg
    # walk the hardening segments
    k = 0
    while k < n - 2 and alpha >= table[k + 1, 0]:
        k += 1
    dg = 0.0
    while True:
        a0 = table[k, 0]
        s0 = table[k, 1]
        da = table[k + 1, 0] - a0
        h = (table[k + 1, 1] - s0) / da if da > 0.0 else 0.0
        # |σ*| − E Δγ = s0 + h (α + Δγ − a0)
        dg = (a - s0 - h * (alpha - a0)) / (E + h)
        if k < n - 2 and alpha + dg > table[k + 1, 0]:
            k += 1
            continue
        break
    if dg < 0.0:
        dg = 0.0
    return sig - sgn * E * dg, ep + sgn * dg, alpha + dg, dg
