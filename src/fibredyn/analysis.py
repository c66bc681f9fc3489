"""Metrics from histories: force–strain curve features, orientation, energies.

Conventions (seed paper §3): engineering strain ε = frame displacement / initial
cell length in x; force in mN (reaction on the moving frame half).
"""

from __future__ import annotations

import numpy as np


def hermans_from_positions(x: np.ndarray, conn: np.ndarray, active: np.ndarray | None = None,
                           axis: int = 0) -> float:
    """Herman's orientation parameter in the x–z plane, 2⟨cos²φ⟩ − 1 (length-weighted
    over element projections; φ from the loading axis x). 1: all along x, −1: all
    along z, 0: isotropic."""
    d = x[conn[:, 1]] - x[conn[:, 0]]
    dx, dz = d[:, 0], d[:, 2]
    if active is not None:
        dx, dz = dx[active], dz[active]
    l2 = dx * dx + dz * dz
    ln = np.sqrt(l2)
    tot = ln.sum()
    if tot <= 0:
        return 0.0
    c2 = (dx * dx if axis == 0 else dz * dz) / np.where(l2 > 0, l2, 1.0)
    return float(2.0 * (ln * c2).sum() / tot - 1.0)


def yield_strain(strain: np.ndarray, force: np.ndarray, tol: float = 0.2) -> float | None:
    """Strain where the curve leaves its initial slope: the first point whose secant
    stiffness falls below (1 − tol) × the initial tangent stiffness (fitted on the
    first 2 % of the peak force). None if the curve never departs."""
    if strain.size < 5:
        return None
    fmax = float(np.max(force))
    if fmax <= 0:
        return None
    init = (force > 0.02 * fmax) & (force < 0.25 * fmax)
    idx = np.nonzero(init)[0]
    if idx.size < 2:
        idx = np.arange(1, min(6, strain.size))
    k0 = np.polyfit(strain[idx], force[idx], 1)[0]
    if not np.isfinite(k0) or k0 <= 0:
        return None
    sec = np.where(strain > 0, force / np.maximum(strain, 1e-300), np.inf)
    past = np.nonzero((sec < (1.0 - tol) * k0) & (strain > strain[idx[-1]]))[0]
    return float(strain[past[0]]) if past.size else None


def total_failure_strain(strain: np.ndarray, force: np.ndarray, frac: float = 0.02,
                         window: float = 0.05) -> float | None:
    """Engineering strain beyond which the network carries no load: the first strain
    after the peak from which the force stays below ``frac`` × peak for the rest of the
    curve (which must extend at least ``window`` further). None if it never fails."""
    if strain.size < 3:
        return None
    ip = int(np.argmax(force))
    fmax = force[ip]
    if fmax <= 0:
        return None
    low = force < frac * fmax
    # last index that is not low
    not_low = np.nonzero(~low[ip:])[0]
    last_hi = ip + (not_low[-1] if not_low.size else 0)
    if last_hi + 1 >= strain.size:
        return None
    eps_f = float(strain[last_hi + 1])
    if strain[-1] - eps_f < window:
        return None
    return eps_f


def curve_summary(strain: np.ndarray, force: np.ndarray, breaks_strain: np.ndarray,
                  kinetic: np.ndarray, internal: np.ndarray, length: float) -> dict:
    """The summary.json metrics of one tensile curve (units: mN, nJ).

    ``length``: initial cell length in the loading direction (µm), so that the
    absorbed energy ∫F du = length·∫F dε is in nJ."""
    ip = int(np.argmax(force)) if force.size else 0
    absorbed = float(length * np.trapezoid(force, strain)) if force.size > 1 else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(internal > 1e-12, kinetic / internal, 0.0)
    # skip the start-up transient (first 2% of the run)
    start = max(1, int(0.02 * ratio.size))
    return {
        "max_force_mN": float(force[ip]) if force.size else 0.0,
        "strain_at_max_force": float(strain[ip]) if force.size else 0.0,
        "yield_strain": yield_strain(strain, force),
        "total_failure_strain": total_failure_strain(strain, force),
        "n_breaks": int(breaks_strain.size),
        "absorbed_energy_nJ": absorbed,
        "max_kinetic_to_internal_energy": float(np.max(ratio[start:])) if ratio.size > start else 0.0,
    }
