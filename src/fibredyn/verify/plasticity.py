"""Plasticity cases: a single PAN fibre's tension curve to its break (Table 1 of the
seed paper) and the moment–curvature of an elastic–perfectly plastic circular section
(at first yield, fully plastic and in between), against the bilinear law and the exact
section integrals of :mod:`fibredyn.verify.references`."""

from __future__ import annotations

import math
import time

import numpy as np

from ..bc import Fixed, NodalMotion
from ..elements.section import CircularSection
from ..materials import ElastoPlastic, pan_table1
from ..solver import CentralDifference, Simulation
from . import references as vr
from .harness import CaseResult, cached, result
from .setups import E_PAN, NU, RHO_PAN, straight_fibre

#: yield stress of PAN (Table 1 of the seed paper), GPa
SIGMA_Y_PAN = 0.46307

#: Pass tolerances (relative errors), requirements of the issue that asked for the suite
TOLERANCES: dict[str, float] = {
    "tension_curve": 0.01,
    "tension_break": 0.01,
    "plastic_bending_curve": 0.03,
    "plastic_bending_yield": 0.03,
    "plastic_bending_plastic": 0.03,
}


# ---------------------------------------------------------------------------- 5. tension
def _tension_run(quick: bool) -> dict:
    """PAN (Table 1) fibre, D = 0.6 µm, L = 20 µm, clamped at X = 0 and pulled at
    X = L with a prescribed displacement whose velocity rises smoothly to V over 20
    axial periods (then constant) until the first break."""
    mat = pan_table1()
    ef = mat.failure_strain
    if ef is None:
        raise RuntimeError("pan_table1() has no failure_strain; the tension case needs one")
    L, D = 20.0, 0.6
    n = 4
    V = 2.0 if quick else 1.0
    c = vr.bar_wave_speed(mat.youngs_modulus, mat.density)
    Ta = 20.0 * 4.0 * L / c

    def u(t):
        s = t / Ta
        if s < 1.0:
            return V * Ta * (s**3 - 0.5 * s**4)
        return V * Ta * (0.5 + s - 1.0)

    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    sim = Simulation(model, CentralDifference(),
                     constraints=[Fixed([0], name="clamp"),
                                  NodalMotion([tip], dofs="x", displacement=u, name="pull"),
                                  Fixed([tip], dofs=("y", "z", "rx", "ry", "rz"), name="guide")],
                     failure=True, history_every=20)
    t0 = time.perf_counter()
    t_end = 1.05 * (ef * L / V + 0.5 * Ta)
    sim.run(t_end=t_end, until=lambda s: len(s.breaks) > 0, check_every=1)
    h = sim.histories()
    A = math.pi * D * D / 4.0
    # reactions are averages over each history interval: evaluate the strain at its middle
    # A reaction in the histories is the mean over the steps n of an interval
    # (t_{k-1}, t_k], each evaluated at the configuration x_n of the step's start
    # t_n = t_{k-1}, ..., t_k − dt: its strain is u at the mean of those times.
    tt = h["time"]
    tm = 0.5 * (tt[1:] + tt[:-1]) - 0.5 * sim.dt
    eps = np.array([u(t) for t in tm]) / L
    sig = h["pull.fx"][1:] / A
    late = eps > 2.0 * mat.yield_strain
    ke_ratio = float(np.max(h["kinetic"][1:][late]
                            / (h["strain"][1:][late] + h["plastic_work"][1:][late])))
    return {"mat": mat, "eps": eps, "sig": sig, "breaks": list(sim.breaks), "u": u, "L": L,
            "V": V, "n": n, "ke_ratio": ke_ratio, "wall": time.perf_counter() - t0}


def case_tension_curve(quick: bool = False) -> CaseResult:
    """Nominal stress (pull reaction / A0) vs engineering strain of a single PAN fibre
    pulled quasi-statically (1 m/s over 20 µm, 0.05 /µs, started over 20 axial periods)
    vs the bilinear law, at 13 strains from 0.005 to 0.7: the material law. (At the
    test's 20 m/s over 100 µm with 2 µm elements it holds within 0.45 %; with the test's
    start, a ramp over a strain of 0.005, the fibre rings and the stress below ε = 0.02
    is off by up to 7.6 %: docs/verification.md.)"""
    r = cached(("tension", quick), lambda: _tension_run(quick))
    mat = r["mat"]
    eps, sig = r["eps"], r["sig"]
    samples = np.array([0.005, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6,
                        0.7])
    samples = samples[samples < eps.max()]
    s_c = np.interp(samples, eps, sig)
    s_r = vr.bilinear_uniaxial(samples, mat.youngs_modulus, mat.yield_stress,
                               mat.tangent_modulus)
    err = np.abs(s_c - s_r) / np.abs(s_r)
    k = int(np.argmax(err))
    note = (f"pull at V={r['V']:g} m/s, {r['n']} elements; worst of {samples.size} strains "
            f"0.005..0.7 at ε={samples[k]:g} (GPa); KE/(U+Wp) ≤ {r['ke_ratio']:.1e} past 2ε_y")
    return result("tension_curve", s_r[k], s_c[k], TOLERANCES["tension_curve"], note,
                   rel_error=float(err[k]),
                   strains=samples.tolist(), computed_stress=s_c.tolist(),
                   reference_stress=s_r.tolist(), unit="GPa")


def case_tension_break(quick: bool = False) -> CaseResult:
    """Engineering strain (end displacement / L) at the first break vs ε_f = 0.726, pulled
    quasi-statically as in the case above. (At the test's 20 m/s over 100 µm: −0.18 %
    with a slow start, −1.7 % with the test's ramp over a strain of 0.005.)"""
    r = cached(("tension", quick), lambda: _tension_run(quick))
    ef = r["mat"].failure_strain
    if not r["breaks"]:
        return result("tension_break", ef, math.nan, TOLERANCES["tension_break"],
                       "no break recorded",
                       rel_error=math.inf, unit="1")
    b = r["breaks"][0]
    eb = r["u"](b["time"]) / r["L"]
    return result("tension_break", ef, eb, TOLERANCES["tension_break"],
                   f"first break: element {b['element']} at t={b['time']:.4g} µs; "
                   f"strain = end displacement / L; {len(r['breaks'])} break event(s)", unit="1")


# ---------------------------------------------------------------------------- 6. plastic bending
def _plastic_bending_run(quick: bool) -> dict:
    """Short cantilever (L = 4 µm, D = 1 µm, 4 elements) of an elastic–perfectly
    plastic material; the tip rotation about z is prescribed (smooth start, then a
    constant rate up to 20 κ_y L over 120 first-mode periods), tip translations free
    (pure bending). M = tip reaction moment, κ = tip rotation / L.

    The problem is kept planar (z, rx, ry held at every node): at M ≈ M_p the
    section's in-plane tangent stiffness vanishes and the round-off asymmetry of the
    section rule seeds an out-of-plane motion under the fixed-axis end rotation that
    grows exponentially. No damping: mass-proportional damping forces give the moment
    a gradient along the beam, and with a flat M(κ) the curvature then localises in
    the tip element (κ = θ/L would no longer be the section curvature)."""
    E, sy = E_PAN, SIGMA_Y_PAN
    mat = ElastoPlastic(name="EPP", youngs_modulus=E, poisson=NU, density=RHO_PAN,
                        yield_stress=sy, tangent_modulus=0.0)
    L, D, n = 4.0, 1.0, 4
    ky = 2.0 * sy / (E * D)
    th_max = 20.0 * ky * L
    T1 = 1.0 / vr.cantilever_first_frequency(E, RHO_PAN, D, L)
    Tr = 120.0 * T1  # ~15k steps, cheap: no quick variant

    def theta(t):
        # C1 start (quadratic over 10 % of the ramp), then linear; θ(Tr) = th_max
        s = t / Tr
        a = 0.1
        g = s * s / (2.0 * a) if s < a else s - 0.5 * a
        return th_max * g / (1.0 - 0.5 * a)

    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    section = CircularSection()
    sim = Simulation(model, CentralDifference(), section=section,
                     constraints=[Fixed([0], name="root"),
                                  Fixed(np.arange(1, model.n_nodes), dofs=("z", "rx", "ry"),
                                        name="plane"),
                                  NodalMotion([tip], dofs="rz", displacement=theta, name="rot")],
                     failure=False, history_every=10)
    t0 = time.perf_counter()
    sim.run(t_end=Tr)
    h = sim.histories()
    tt = h["time"]
    tm = 0.5 * (tt[1:] + tt[:-1]) - 0.5 * sim.dt  # see _tension_run
    kap = np.array([theta(t) for t in tm]) / L
    M = h["rot.mz"][1:]
    R = sim.state.R
    ang = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    k_el = np.diff(ang) / model.lengths()
    k_end = theta(sim.state.t) / L
    spread = float(np.max(np.abs(k_el - k_end)) / k_end)
    return {"E": E, "sy": sy, "D": D, "ky": ky, "kap": kap, "M": M, "n": n, "L": L,
            "section": section, "spread": spread, "wall": time.perf_counter() - t0}


def case_plastic_bending_curve(quick: bool = False) -> CaseResult:
    """Moment–curvature of an elastic–perfectly plastic circular section in pure
    bending vs the exact integral, at κ/κ_y = 0.5 … 19."""
    r = cached(("pbend", quick), lambda: _plastic_bending_run(quick))
    ratios = np.array([0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 19.0])
    ks = ratios * r["ky"]
    Mc = np.interp(ks, r["kap"], r["M"])
    Mr = vr.circular_section_moment_curvature(ks, r["D"], r["E"], r["sy"])
    err = np.abs(Mc - Mr) / np.abs(Mr)
    k = int(np.argmax(err))
    sec = r["section"]
    note = (f"elastic-perfectly plastic, {r['n']} elements, section {sec.n_rings}×"
            f"{sec.n_angles}; worst of κ/κ_y = {', '.join(f'{x:g}' for x in ratios)} "
            f"at {ratios[k]:g} (mN·µm); element curvatures within {r['spread']:.1%} of "
            f"θ/L at the end")
    return result("plastic_bending_curve", Mr[k], Mc[k], TOLERANCES["plastic_bending_curve"],
                   note, rel_error=float(err[k]),
                   kappa_ratio=ratios.tolist(), moment=Mc.tolist(), moment_ref=Mr.tolist(),
                   unit="mN·µm")


def case_plastic_bending_yield(quick: bool = False) -> CaseResult:
    """Moment at the first-yield curvature vs M_y = σ_y πD³/32."""
    r = cached(("pbend", quick), lambda: _plastic_bending_run(quick))
    My = vr.circular_yield_moment(r["D"], r["sy"])
    Mc = float(np.interp(r["ky"], r["kap"], r["M"]))
    return result("plastic_bending_yield", My, Mc, TOLERANCES["plastic_bending_yield"],
                   "moment at first-yield curvature κ_y = 2σ_y/(ED) vs M_y = σ_y πD³/32",
                   unit="mN·µm")


def case_plastic_bending_plastic(quick: bool = False) -> CaseResult:
    """Moment at κ = 19 κ_y vs the fully plastic moment M_p = σ_y D³/6."""
    r = cached(("pbend", quick), lambda: _plastic_bending_run(quick))
    Mp = vr.circular_plastic_moment(r["D"], r["sy"])
    k = 19.0 * r["ky"]
    Mc = float(np.interp(k, r["kap"], r["M"]))
    exact = float(vr.circular_section_moment_curvature(k, r["D"], r["E"], r["sy"]))
    return result("plastic_bending_plastic", Mp, Mc, TOLERANCES["plastic_bending_plastic"],
                   f"moment at κ = 19 κ_y vs M_p = σ_y D³/6 (exact M there = "
                   f"{exact / Mp:.4f} M_p; 3×12 section rule integrates M_p +1.2 %)",
                   unit="mN·µm")
