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


def yield_strain(strain: np.ndarray, force: np.ndarray) -> float | None:
    """Strain at which the network "effectively yields" (seed paper §3): the knee of a
    continuous bilinear least-squares fit to the curve from 0 to the maximum force
    (first segment through the origin). None if the curve is too short or has no knee
    (the second slope is not below the first)."""
    ip = int(np.argmax(force))
    e = np.asarray(strain[: ip + 1], dtype=float)
    f = np.asarray(force[: ip + 1], dtype=float)
    if e.size < 6 or f[-1] <= 0:
        return None
    best = None
    for k in range(2, e.size - 2):
        ek = e[k]
        if ek <= 0:
            continue
        # model: f = a·e (e <= ek), a·ek + b·(e − ek) (e > ek); linear least squares in a, b
        A = np.stack([np.minimum(e, ek), np.maximum(e - ek, 0.0)], axis=1)
        coef, *_ = np.linalg.lstsq(A, f, rcond=None)
        res = float(np.sum((A @ coef - f) ** 2))
        if best is None or res < best[0]:
            best = (res, ek, coef)
    if best is None:
        return None
    _, ek, (a, b) = best
    if not (a > 0 and b < a):
        return None
    return float(ek)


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
                  kinetic: np.ndarray, internal: np.ndarray, length: float,
                  skip_strain: float = 0.01) -> dict:
    """The summary.json metrics of one tensile curve (units: mN, nJ).

    ``length``: initial cell length in the loading direction (µm), so that the
    absorbed energy ∫F du = length·∫F dε is in nJ. The kinetic/internal energy ratio
    is taken after the start-up (strain > ``skip_strain``; the test uses 0.03): before
    it the internal energy is still tiny and the ratio is dominated by the kinetic
    energy of the fibres that simply translate with the moving frame half."""
    ip = int(np.argmax(force)) if force.size else 0
    absorbed = float(length * np.trapezoid(force, strain)) if force.size > 1 else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(internal > 1e-12, kinetic / internal, 0.0)
    past = np.nonzero(strain > skip_strain)[0]
    start = int(past[0]) if past.size else ratio.size
    return {
        "max_force_mN": float(force[ip]) if force.size else 0.0,
        "strain_at_max_force": float(strain[ip]) if force.size else 0.0,
        "yield_strain": yield_strain(strain, force),
        "total_failure_strain": total_failure_strain(strain, force),
        "n_breaks": int(breaks_strain.size),
        "absorbed_energy_nJ": absorbed,
        "max_kinetic_to_internal_energy": float(np.max(ratio[start:])) if ratio.size > start else 0.0,
    }
