"""Analytic and semi-analytic reference solutions of the verification cases (numpy/scipy only).

Units: µm, µs, µg; E and stresses in GPa (= mN/µm²), EI in mN·µm², moments in
mN·µm (= nJ), density in µg/µm³, frequencies in MHz (1/µs), speeds in µm/µs (= m/s).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

#: first root of 1 + cos(x) cosh(x) = 0 (clamped–free beam)
CANTILEVER_BETA1 = 1.8751040687119611


# ---------------------------------------------------------------- large-deflection cantilever
def _elastica_rhs(_s: float, y: np.ndarray, lam: float) -> list[float]:
    th, dth = y[0], y[1]
    return [dth, -lam * math.cos(th), math.cos(th), math.sin(th)]


def _elastica_shoot(q: float, lam: float) -> np.ndarray:
    sol = solve_ivp(
        _elastica_rhs,
        (0.0, 1.0),
        [0.0, q, 0.0, 0.0],
        args=(lam,),
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
    )
    return sol.y[:, -1]


def elastica_cantilever_tip(load_param: float) -> tuple[float, float]:
    """Tip displacement of the large-deflection (elastica) cantilever under a dead tip load.

    Inextensible, unshearable cantilever clamped horizontally at s = 0, loaded at the
    free end by a force P of fixed direction perpendicular to the undeformed axis.
    With ``load_param`` λ = PL²/EI and arc length s ∈ [0, 1] (units of L), the slope
    θ(s) obeys ``θ'' = −λ cos θ``, θ(0) = 0, θ'(1) = 0; it is solved by shooting on
    θ'(0) ∈ (0, λ] (solve_ivp DOP853, rtol 1e-12, and brentq).

    Returns
    -------
    (u/L, w/L) : horizontal shortening of the tip and its deflection along P, both
        divided by L. λ = 1 gives (0.05643, 0.30172).
    """
    lam = float(load_param)
    if lam < 0.0 or not math.isfinite(lam):
        raise ValueError(f"load_param = {load_param!r} is invalid; allowed: finite, >= 0")
    if lam == 0.0:
        return 0.0, 0.0
    # f(q) = θ'(1) for q = θ'(0). f(λ) >= 0 since θ'(0) = λ x_tip/L <= λ. The physical
    # (stable) branch has θ' > 0 on [0, 1): it is the largest root of f, so bracket it by
    # scanning q down from λ (for large λ, f has further roots at small q: looped shapes).
    f = lambda q: _elastica_shoot(q, lam)[1]  # noqa: E731
    hi, f_hi = lam, f(lam)
    if f_hi == 0.0:
        q = hi
    else:
        for lo in lam * np.linspace(1.0, 0.0, 201)[1:]:
            f_lo = f(lo)
            if f_lo <= 0.0:
                break
            hi = lo
        q = brentq(f, lo, hi, xtol=1e-14, rtol=1e-14)
    end = _elastica_shoot(q, lam)
    return 1.0 - float(end[2]), float(end[3])


def elastica_cantilever_tip_elliptic(load_param: float) -> tuple[float, float]:
    """Exact elliptic-integral solution of the same problem as :func:`elastica_cantilever_tip`.

    With tip angle θ0, k² = (1 + sin θ0)/2 and sin φ1 = 1/(√2 k):
    √λ = K(k) − F(φ1, k) fixes θ0; then x_tip/L = √(2 sin θ0 / λ) and
    w/L = 1 − 2 (E(k) − E(φ1, k)) / √λ. Returns (u/L, w/L) with u = L − x_tip.
    """
    lam = float(load_param)
    if lam < 0.0 or not math.isfinite(lam):
        raise ValueError(f"load_param = {load_param!r} is invalid; allowed: finite, >= 0")
    if lam == 0.0:
        return 0.0, 0.0

    def parts(th0: float) -> tuple[float, float, float]:
        m = 0.5 * (1.0 + math.sin(th0))
        phi1 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
        return m, phi1, ellipk(m) - ellipkinc(phi1, m)

    th0 = brentq(lambda t: parts(t)[2] - math.sqrt(lam), 1e-15, 0.5 * math.pi - 1e-15, xtol=1e-15)
    m, phi1, _ = parts(th0)
    x = math.sqrt(2.0 * math.sin(th0) / lam)
    w = 1.0 - 2.0 * (ellipe(m) - ellipeinc(phi1, m)) / math.sqrt(lam)
    return 1.0 - x, float(w)


# ---------------------------------------------------------------- end moment (roll-up)
def circle_rollup_moment(EI: float, L: float) -> float:
    """End moment (mN·µm) that rolls a cantilever of length L (µm) into a full circle: 2πEI/L."""
    return 2.0 * math.pi * EI / L


def cantilever_end_moment_shape(
    M: float, EI: float, L: float, s: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Deformed centre line of a cantilever under an end moment M: a circular arc of radius EI/M.

    Clamped at the origin along +x, bending towards +y for M > 0. ``s`` (µm) are arc
    lengths in [0, L] (default 101 evenly spaced). Returns (x, y), each shaped like s, µm:
    ``x = R sin(s/R)``, ``y = R (1 − cos(s/R))`` with R = EI/M (straight line for M = 0).
    """
    s_arr = np.linspace(0.0, L, 101) if s is None else np.asarray(s, dtype=np.float64)
    if M == 0.0:
        return s_arr.copy(), np.zeros_like(s_arr)
    R = EI / M
    return R * np.sin(s_arr / R), R * (1.0 - np.cos(s_arr / R))


# ---------------------------------------------------------------- plastic bending of a circle
def circular_section_moment_curvature(
    kappa: Any, D: float, E: float, sigma_y: float, H: float = 0.0
) -> Any:
    """Bending moment (mN·µm) of a solid circular section at curvature ``kappa`` (1/µm).

    Exact integration of a monotonic uniaxial law over the section (radius R = D/2):
    elastic core |y| < c = σ_y/(E|κ|), plastic outside. For y ∈ [0, R],
    ``∫ y² √(R²−y²) dy = y(2y²−R²)√(R²−y²)/8 + R⁴ asin(y/R)/8`` and
    ``∫ y √(R²−y²) dy = −(R²−y²)^{3/2}/3``, giving for c < R

        M = 4Eκ [c(2c²−R²)√(R²−c²)/8 + R⁴ asin(c/R)/8] + (4/3) σ_y (R²−c²)^{3/2}
            + 4E_t κ [J2(R) − J2(c) − c (R²−c²)^{3/2}/3],

    J2 the first antiderivative; M = EIκ for c >= R. E_t = E·H/(E+H) is the post-yield
    slope for plastic modulus H (GPa; H = 0: elastic–perfectly plastic). Limits:
    first yield M_y = σ_y π D³/32 at κ_y = 2σ_y/(E D); fully plastic M_p = σ_y D³/6
    (H = 0, κ → ∞). Vectorised over ``kappa``; odd in κ.
    """
    k = np.asarray(kappa, dtype=np.float64)
    R = 0.5 * D
    Et = E * H / (E + H) if H > 0.0 else 0.0
    ak = np.abs(k)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(ak > 0.0, np.minimum(sigma_y / (E * ak), R), R)
    root = np.sqrt(np.maximum(R * R - c * c, 0.0))

    def j2(y: np.ndarray) -> np.ndarray:
        return (
            y * (2.0 * y * y - R * R) * np.sqrt(np.maximum(R * R - y * y, 0.0)) / 8.0
            + R**4 * np.arcsin(np.clip(y / R, -1.0, 1.0)) / 8.0
        )

    core = 4.0 * E * ak * j2(c)
    plastic = 4.0 / 3.0 * sigma_y * root**3
    harden = 4.0 * Et * ak * (j2(np.full_like(c, R)) - j2(c) - c * root**3 / 3.0)
    m = np.sign(k) * (core + plastic + harden)
    return float(m) if m.ndim == 0 else m


def circular_yield_moment(D: float, sigma_y: float) -> float:
    """First-yield moment σ_y π D³/32 (mN·µm)."""
    return sigma_y * math.pi * D**3 / 32.0


def circular_plastic_moment(D: float, sigma_y: float) -> float:
    """Fully plastic moment σ_y D³/6 (mN·µm)."""
    return sigma_y * D**3 / 6.0


# ---------------------------------------------------------------- dynamics, 1D laws
def cantilever_first_frequency(E: float, rho: float, D: float, L: float) -> float:
    """First bending frequency (MHz) of a clamped–free solid circular beam (Euler–Bernoulli).

    f1 = (1.8751²/2π) √(EI/(ρ A L⁴)), I = πD⁴/64, A = πD²/4; E GPa, ρ µg/µm³, D and L µm.
    """
    I = math.pi * D**4 / 64.0
    A = math.pi * D**2 / 4.0
    return CANTILEVER_BETA1**2 / (2.0 * math.pi) * math.sqrt(E * I / (rho * A * L**4))


def bar_wave_speed(E: float, rho: float) -> float:
    """Longitudinal bar wave speed √(E/ρ), µm/µs (= m/s)."""
    return math.sqrt(E / rho)


def bilinear_uniaxial(eps: Any, E: float, sy: float, Et: float) -> Any:
    """Monotonic bilinear nominal stress (GPa) at engineering strain ``eps`` (vectorised, odd).

    σ = Eε for |ε| <= σ_y/E, else σ_y + E_t(|ε| − σ_y/E), with the sign of ε.
    """
    e = np.asarray(eps, dtype=np.float64)
    a = np.abs(e)
    ey = sy / E
    s = np.sign(e) * np.where(a <= ey, E * a, sy + Et * (a - ey))
    return float(s) if s.ndim == 0 else s


# ---------------------------------------------------------------- capstan (belt friction)
def capstan_ratio(mu: float, theta: float, friction_radius: float = 1.0,
                  tension_radius: float = 1.0) -> float:
    """Tension ratio T_pull/T_hold of a flexible fibre sliding steadily over a fixed drum
    (Euler–Eytelwein capstan law) with wrap angle ``theta`` (rad) and sliding friction
    coefficient ``mu``: ``exp(μθ·R_f/R_t)``.

    For a filament of negligible thickness R_f = R_t and the law is the textbook
    ``e^{μθ}``. A fibre of radius r on a drum of radius R carries its tension along its
    axis (R_t = R + r) while the friction acts at the contact (R_f = R, the drum's
    surface, for a beam-to-beam contact that applies the friction at the surfaces): the
    torque balance about the drum axis, ``R_t dT = R_f μ dN`` with ``dN = T dφ`` (bending
    stiffness and inertia neglected: tension ≫ EI/R², speed² ≪ T/(ρA)), gives the
    exponent μθ·R_f/R_t. Radii in µm (only their ratio enters).
    """
    mu = float(mu)
    theta = float(theta)
    rf = float(friction_radius)
    rt = float(tension_radius)
    if not (math.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"mu = {mu!r} is invalid; allowed: finite, >= 0")
    if not (math.isfinite(theta) and theta >= 0.0):
        raise ValueError(f"theta = {theta!r} rad is invalid; allowed: finite, >= 0")
    if not (math.isfinite(rf) and math.isfinite(rt) and rf > 0.0 and rt > 0.0):
        raise ValueError(f"friction_radius = {rf!r}, tension_radius = {rt!r} µm are "
                         "invalid; allowed: finite, > 0")
    return math.exp(mu * theta * rf / rt)


# ---------------------------------------------------------------- adhesion (DMT / JKR)
def crossed_cylinders_relative_curvatures(r1: float, r2: float, theta: float) -> tuple[float, float]:
    """Relative curvatures (A, B), 1/µm, of two cylinders of radii r1, r2 (µm) whose axes
    cross at ``theta`` (rad): the gap between them near the closest point is
    ``h = h0 + A x² + B y²`` with (Johnson, *Contact Mechanics*, 1985, §4.1)
    ``A + B = (1/r1 + 1/r2)/2`` and
    ``B − A = ½ √((1/r1)² + (1/r2)² + 2 cos 2θ/(r1 r2))``."""
    r1, r2, theta = float(r1), float(r2), float(theta)
    if not (math.isfinite(r1) and math.isfinite(r2) and r1 > 0.0 and r2 > 0.0):
        raise ValueError(f"r1 = {r1!r}, r2 = {r2!r} µm are invalid; allowed: finite, > 0")
    if not (math.isfinite(theta) and 0.0 < theta <= math.pi):
        raise ValueError(f"theta = {theta!r} rad is invalid; allowed: in (0, π]")
    s = 0.5 * (1.0 / r1 + 1.0 / r2)
    d = 0.5 * math.sqrt(max(0.0, 1.0 / r1**2 + 1.0 / r2**2 + 2.0 * math.cos(2.0 * theta) / (r1 * r2)))
    return 0.5 * (s - d), 0.5 * (s + d)


def dmt_pull_off_crossed(w: float, r1: float, r2: float, theta: float = 0.5 * math.pi) -> float:
    """DMT pull-off force (mN) of two rigid-like crossed cylinders (radii µm, axes at
    ``theta`` rad) with the work of adhesion ``w`` (mN/µm = nJ/µm²; 1 J/m² = 1e-3):
    Derjaguin's approximation over the gap ``h = h0 + A x² + B y²`` of
    :func:`crossed_cylinders_relative_curvatures` gives ``F = π w /√(AB) = 2π w R_e``
    with ``R_e = 1/(2√(AB))`` (= √(r1 r2) at 90°, √(r1 r2)/sin θ in general); the DMT
    pull-off (Derjaguin, Muller & Toporov 1975; Johnson 1985 §5.5) is that force at
    contact. The JKR value (Johnson, Kendall & Roberts 1971) is 3/4 of it."""
    w = float(w)
    if not (math.isfinite(w) and w >= 0.0):
        raise ValueError(f"w = {w!r} mN/µm is invalid; allowed: finite, >= 0")
    a, b = crossed_cylinders_relative_curvatures(r1, r2, theta)
    return math.pi * w / math.sqrt(a * b)
