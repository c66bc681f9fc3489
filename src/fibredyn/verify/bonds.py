"""Bond cases: a bonded (welded) crossing carrying tension, and breakable bonds failed
by opening, shearing, bending, twisting and opening with bending, against their
strengths and fracture energies (docs/theory.md §5.2); the peak and energy cases run
with two time-step safety factors and two element lengths."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..bc import Fixed, NodalMotion, PointLoad, RigidBody
from ..contact.beam_contact import BeamContact
from ..solver import CentralDifference, Simulation
from .harness import CaseResult, cached, result
from .setups import LOAD, D, crossed_pair, fibre_nodes, penalty_stiffness, smooth


# ---------------------------------------------------------------------------- bonded
def _bonded_run(quick: bool) -> dict:
    """Crossed fibres in bonded mode, B starting with a 1 nm overlap (the bond forms at
    the first step); A fixed, B a rigid body free in y then pulled off A by T = LOAD."""
    model = crossed_pair(gap=-0.001, length_b=3.0)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    contact = BeamContact(mode="bonded")
    sim0 = Simulation(model, CentralDifference(), failure=False)
    dt = sim0.dt
    sim = Simulation(model, CentralDifference(), contact=[contact],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"x": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0,
                                                "rz": 0.0}, name="B")],
                     loads=[PointLoad(b, "y", LOAD / len(b),
                                      history=lambda t: smooth(t, 500 * dt, 2000 * dt))],
                     failure=False, history_every=200)
    sim.run(t_end=(5000 if quick else 8000) * dt)
    h = sim.histories()
    x = sim.state.x
    # axis distance at the bond (A and B cross at x = 0.2, z = 0)
    sep = float(np.min(x[b, 1])) - 0.0
    kn = penalty_stiffness(contact, sim, 0, model.n_elements - 1)
    return {"reaction": float(h["A.fy"][-1]), "uy": float(h["B.uy"][-1]),
            "stretch": sep - D, "penalty_stretch": LOAD / kn, "n_bonds": int(contact.bonds_i.size)}


def case_bonded_tension(quick: bool = False) -> CaseResult:
    """Bonded mode: two welded crossed fibres pulled apart by 0.01 mN carry the
    tension across the cross-link (support reaction = −T) and separate only by the
    penalty stretch T/k_n."""
    r = cached(("bonded", quick), lambda: _bonded_run(quick))
    ok = r["n_bonds"] > 0 and r["stretch"] < 2.0 * r["penalty_stretch"] + 0.001
    return result("contact_bonded_tension", LOAD, -r["reaction"], 0.01,
                   f"{r['n_bonds']} bond(s); surface separation {r['stretch']:.3g} µm vs "
                   f"penalty stretch T/k_n = {r['penalty_stretch']:.3g} µm", passed=ok,
                   unit="mN", **r)


# ---------------------------------------------------------------------------- breakable bonds
#: bond law of the breakable-bond cases: strengths N = S = LOAD (mN), fracture energies
#: G_n, G_s (nJ): critical separations 2G/F = 0.04 and 0.06 µm, small against the
#: fibre radius (the bond's separations are measured along the line joining its
#: material points, docs/theory.md §5.2)
BOND_LAW = {"normal_strength": LOAD, "shear_strength": LOAD, "normal_energy": 2e-4,
            "shear_energy": 3e-4}
#: pulling speed of the bond cases, m/s (= µm/µs)
BOND_SPEED = 0.2
#: the time-step safety factors and element lengths (µm) each bond case is run with
BOND_SAFETY = (0.8, 0.4)
BOND_ELEMENTS = (1.0, 0.5)


def bond_pull_simulation(direction: str, safety: float = 0.8, element: float = 1.0,
                         law: dict | None = None) -> tuple[Simulation, BeamContact, float]:
    """(simulation, contact, end time µs) of a bonded crossing pulled apart: fibre A
    (along x) fixed, fibre B (along z, 2.2 µm: it crosses A inside an element for both
    element lengths, so no neighbouring element pair touches; 1 pm overlap, so the bond
    forms at the first step) with its end nodes moved at BOND_SPEED (ramped over
    0.05 µs) along ``direction`` "y" (normal) or "x" (shear), its interior free, until
    1.3 times the critical separation; the bond law ``law`` (default
    :data:`BOND_LAW`); everything else the pipeline's defaults
    (``BeamContact(mode="bonded")``, the test's time-step safety factor 0.8)."""
    from ..contact.bonds import BondLaw

    model = crossed_pair(gap=-1e-6, length_b=2.2, element=element)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    ends = np.array([b[0], b[-1]])
    bl = BondLaw(**(law or BOND_LAW))
    G = float(bl.normal_energy if direction == "y" else bl.shear_energy)  # type: ignore[arg-type]
    F = bl.normal_strength if direction == "y" else bl.shear_strength
    travel = 1.3 * 2.0 * G / F
    t_r = 0.05
    v = BOND_SPEED

    def u(t: float) -> float:
        return v * t * t / (2 * t_r) if t < t_r else v * (t - 0.5 * t_r)

    others = tuple(d for d in ("x", "y", "z", "rx", "ry", "rz") if d != direction)
    contact = BeamContact(mode="bonded", bonds=bl)
    sim = Simulation(model, CentralDifference(safety=safety), contact=[contact],
                     constraints=[Fixed(a, name="A"), Fixed(ends, others, name="Bhold"),
                                  NodalMotion(ends, (direction,), displacement=u, name="B")],
                     failure=False, history_every=1)
    return sim, contact, travel / v + t_r


def _bond_pull(direction: str, safety: float, element: float) -> dict:
    """:func:`bond_pull_simulation` run to its end: peak force (mN) on A along the pull,
    the bond's dissipated work (nJ), and the references."""
    sim, contact, t_end = bond_pull_simulation(direction, safety, element)
    sim.run(t_end=t_end)
    law = contact.bond_law
    h = sim.histories()
    f = -h[f"A.f{direction}"] if direction == "y" else np.abs(h[f"A.f{direction}"])
    return {"peak_mN": float(f.max()), "work_nJ": float(h["bond_damage_work"][-1]),
            "strength_mN": law.normal_strength if direction == "y" else law.shear_strength,
            "energy_nJ": law.normal_energy if direction == "y" else law.shear_energy,
            "n_bonds": int(contact.bonds_i.size), "n_broken": len(contact.bond_breaks),
            "dt_us": sim.dt, "n_steps": sim.state.step,
            "energy_error": float(h["energy_error"][-1]),
            "reaction_work_nJ": float(h["reaction_work"][-1])}


def _bond_runs(direction: str, quick: bool) -> list[dict]:
    combos = [(BOND_SAFETY[0], BOND_ELEMENTS[0])] if quick else \
        [(sf, el) for sf in BOND_SAFETY for el in BOND_ELEMENTS]
    out = []
    for sf, el in combos:
        r = cached(("bond", direction, sf, el), lambda sf=sf, el=el: _bond_pull(direction, sf, el))
        out.append({"safety": sf, "element_um": el, **r})
    return out


def _bond_case(name: str, direction: str, what: str, quick: bool) -> CaseResult:
    runs = _bond_runs(direction, quick)
    ref_key, got_key, tol = ("strength_mN", "peak_mN", 0.02) if what == "peak" else \
        ("energy_nJ", "work_nJ", 0.05)
    ok = all(r["n_bonds"] == 1 and r["n_broken"] == 1 for r in runs)
    label = "peak force (mN)" if what == "peak" else "bond_damage_work (nJ)"
    return _worst_run(name, runs, ref_key, got_key, tol, label, ok,
                      "mN" if what == "peak" else "nJ")


def _worst_run(name: str, runs: list[dict], ref_key: str, got_key: str, tol: float,
               label: str, ok: bool, unit: str) -> CaseResult:
    """The result of the worst of ``runs`` (the safety × element-length grid); ``unit``:
    that of the compared quantity."""
    errs = [abs(r[got_key] - r[ref_key]) / r[ref_key] for r in runs]
    worst = int(np.argmax(errs))
    rows = "; ".join(f"safety {r['safety']:g}, element {r['element_um']:g} µm: "
                     f"{r[got_key]:.5g}" for r in runs)
    return result(name, runs[worst][ref_key], runs[worst][got_key], tol,
                   f"{label} vs {ref_key}: {rows}", rel_error=max(errs), passed=ok,
                   runs=runs, unit=unit)


def case_bond_normal_peak(quick: bool = False) -> CaseResult:
    """A bonded crossing pulled apart normally: the peak force equals the normal
    strength, for two time-step safety factors and two element lengths."""
    return _bond_case("contact_bond_normal_peak", "y", "peak", quick)


def case_bond_normal_energy(quick: bool = False) -> CaseResult:
    """Same runs: the work dissipated by the bond equals the normal fracture energy."""
    return _bond_case("contact_bond_normal_energy", "y", "energy", quick)


def case_bond_shear_peak(quick: bool = False) -> CaseResult:
    """A bonded crossing sheared apart (B moved along A): peak force vs shear strength."""
    return _bond_case("contact_bond_shear_peak", "x", "peak", quick)


def case_bond_shear_energy(quick: bool = False) -> CaseResult:
    """Same runs: the work dissipated by the bond equals the shear fracture energy."""
    return _bond_case("contact_bond_shear_energy", "x", "energy", quick)


# ---------------------------------------------------------------------------- bond moments
#: bond law of the moment cases: BOND_LAW with moment transfer (the rotational penalty
#: at its full value) and moment strengths of the order of LOAD × the fibre radius,
#: mN·µm; fracture energies G_b, G_t (nJ): critical rotations 2G/M = 0.1 rad
MOMENT_LAW = {**BOND_LAW, "moment_stiffness": 1.0, "bending_strength": 0.003,
              "twisting_strength": 0.002, "bending_energy": 1.5e-4, "twisting_energy": 1e-4}
#: rotation speed of the moment cases, rad/µs
BOND_SPIN = 0.4
#: rotation axis of the rigid fibre B (along z, crossing A along x; the bond normal
#: is y): bending about z (B rolls on A about its own axis), twisting about y
MOMENT_AXES = {"bending": "rz", "twisting": "ry"}


def bond_rotate_simulation(mode: str, safety: float = 0.8, element: float = 1.0,
                           law: dict | None = None, opening: float = 0.0,
                           fix_a: bool | None = None) -> tuple[Simulation, BeamContact, float]:
    """(simulation, contact, end time µs) of a bonded crossing failed by a relative
    rotation: fibre A (along x) clamped at its end nodes, or held at every node with
    ``fix_a`` (default: in bending, where a turn of A's section about z would move its
    surface point sideways, 0.3 µm above its axis, and shear the bond; in twisting A's
    section turns about the bond normal, which moves no surface point, so A's interior
    is free),
    fibre B (along z, 2.2 µm, 1 pm overlap as in :func:`bond_pull_simulation`) a rigid
    body turned about the bond's contact point (the point of the axis distance at r_A
    from A's axis) at BOND_SPIN (ramped over 0.05 µs) about z (``mode`` "bending") or
    y ("twisting"), moved apart normally (y) at ``opening`` µm/µs at the same time,
    until 1.3 times the critical rotation; the bond law ``law`` (default
    :data:`MOMENT_LAW`); everything else the pipeline's defaults."""
    from ..contact.bonds import BondLaw

    gap = -1e-6
    model = crossed_pair(gap=gap, length_b=2.2, element=element)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    bl = BondLaw(**(law or MOMENT_LAW))
    G = float(bl.bending_energy if mode == "bending" else bl.twisting_energy)  # type: ignore[arg-type]
    M = bl.bending_strength if mode == "bending" else bl.twisting_strength
    t_r = 0.05
    w = BOND_SPIN

    def ramp(c: float) -> Callable[[float], float]:
        return lambda t: c * min(t / t_r, 1.0)

    dof = MOMENT_AXES[mode]
    pres: dict = {d: 0.0 for d in ("x", "y", "z", "rx", "ry", "rz")}
    pres[dof] = ramp(w)
    if opening:
        pres["y"] = ramp(opening)
    contact = BeamContact(mode="bonded", bonds=bl)
    if fix_a is None:
        fix_a = mode == "bending"
    hold = Fixed(a if fix_a else np.array([a[0], a[-1]]), name="A")
    sim = Simulation(model, CentralDifference(safety=safety), contact=[contact],
                     constraints=[hold, RigidBody(b, pres, name="B",
                                                  centre=(0.2, 0.5 * (D + gap), 0.0))],
                     failure=False, history_every=1)
    return sim, contact, 1.3 * 2.0 * G / M / w + t_r


def _bond_rotate(mode: str, safety: float, element: float) -> dict:
    """:func:`bond_rotate_simulation` run to its end: peak reaction moment (mN·µm) on B
    about the rotation axis, the bond's dissipated work (nJ), and the references."""
    sim, contact, t_end = bond_rotate_simulation(mode, safety, element)
    law = contact.bond_law
    sim.run(t_end=t_end)
    h = sim.histories()
    m = np.abs(h[f"B.m{MOMENT_AXES[mode][1]}"])
    return {"peak_mNum": float(m.max()), "work_nJ": float(h["bond_damage_work"][-1]),
            "strength_mNum": law.bending_strength if mode == "bending" else
            law.twisting_strength,
            "energy_nJ": law.bending_energy if mode == "bending" else law.twisting_energy,
            "n_bonds": int(contact.bonds_i.size), "n_broken": len(contact.bond_breaks),
            "mode_mixity": contact.bond_breaks[0]["mode_mixity"] if contact.bond_breaks
            else float("nan"),
            "kr_mNum_per_rad": float(contact.bond_stiffnesses(sim.dt)["kr"][0]),
            "dt_us": sim.dt, "n_steps": sim.state.step,
            "energy_error": float(h["energy_error"][-1])}


def _moment_case(name: str, mode: str, what: str, quick: bool) -> CaseResult:
    combos = [(BOND_SAFETY[0], BOND_ELEMENTS[0])] if quick else \
        [(sf, el) for sf in BOND_SAFETY for el in BOND_ELEMENTS]
    runs = []
    for sf, el in combos:
        r = cached(("bond_moment", mode, sf, el),
                    lambda sf=sf, el=el: _bond_rotate(mode, sf, el))
        runs.append({"safety": sf, "element_um": el, **r})
    ref_key, got_key, tol = ("strength_mNum", "peak_mNum", 0.02) if what == "peak" else \
        ("energy_nJ", "work_nJ", 0.05)
    ok = all(r["n_bonds"] == 1 and r["n_broken"] == 1 and r["mode_mixity"] > 0.99
             for r in runs)
    label = "peak moment (mN·µm)" if what == "peak" else "bond_damage_work (nJ)"
    return _worst_run(name, runs, ref_key, got_key, tol, label, ok,
                      "mN·µm" if what == "peak" else "nJ")


def case_bond_bending_peak(quick: bool = False) -> CaseResult:
    """Peak moment of a bonded crossing with moment transfer turned apart in pure
    bending (B turned about its own axis through the contact point, A held) vs the
    bending strength, for two time-step safety factors and two element lengths."""
    return _moment_case("contact_bond_bending_peak", "bending", "peak", quick)


def case_bond_bending_energy(quick: bool = False) -> CaseResult:
    """Work dissipated by the bond of the bending runs vs the bending fracture energy."""
    return _moment_case("contact_bond_bending_energy", "bending", "energy", quick)


def case_bond_twisting_peak(quick: bool = False) -> CaseResult:
    """Peak moment of a bonded crossing with moment transfer turned apart in pure
    twisting (B turned about the bond normal, A clamped at its ends) vs the twisting
    strength, for two time-step safety factors and two element lengths."""
    return _moment_case("contact_bond_twisting_peak", "twisting", "peak", quick)


def case_bond_twisting_energy(quick: bool = False) -> CaseResult:
    """Work dissipated by the bond of the twisting runs vs the twisting fracture energy."""
    return _moment_case("contact_bond_twisting_energy", "twisting", "energy", quick)


#: the mixed case: opening with bending, A held at every node, so the bond's
#: separations follow the prescribed motion; G_n differs from G_b by a factor 2.5
MIXED_LAW = {**MOMENT_LAW, "normal_energy": 6e-5}
#: opening speed of the mixed case, µm/µs: with BOND_SPIN about z, the force and
#: moment reach similar fractions of their strengths
MIXED_OPENING = 0.08


def _bond_mixed() -> dict:
    """Opening + bending to failure: the largest quadratic onset measure
    √((F/N)² + (M/M_b)²) of B's reactions, the dissipated work, the B–K reference
    G_n + (G_b − G_n) B^η from the energy share B at the onset."""
    sim, contact, t_end = bond_rotate_simulation("bending", law=MIXED_LAW,
                                                 opening=MIXED_OPENING, fix_a=True)
    law = contact.bond_law
    sim.run(t_end=t_end)
    h = sim.histories()
    f, m = np.abs(h["B.fy"]), np.abs(h["B.mz"])
    r = np.hypot(f / law.normal_strength, m / law.bending_strength)
    p = int(np.argmax(r))
    rho = float(r[p])
    k = contact.bond_stiffnesses(sim.dt)
    en = f[p] ** 2 / (2.0 * float(k["kn"][0]))
    eb = m[p] ** 2 / (2.0 * float(k["kr"][0]))
    b_at = float(eb / (en + eb))
    work_at = float(h["bond_damage_work"][p])
    gc = law.normal_energy + (law.bending_energy - law.normal_energy) * b_at ** law.bk_exponent  # type: ignore[operator]
    return {"onset_measure": rho, "mode_share_B": b_at, "work_at_peak_nJ": work_at,
            "work_nJ": float(h["bond_damage_work"][-1]), "gc_bk_nJ": gc,
            "n_broken": len(contact.bond_breaks), "n_bonds": int(contact.bonds_i.size)}


def case_bond_mixed_onset(quick: bool = False) -> CaseResult:
    """Largest √((F/N)² + (M/M_b)²) of a bond opened and bent at once vs 1 (the
    quadratic initiation criterion of docs/theory.md §5.2)."""
    r = cached(("bond_mixed",), _bond_mixed)
    return result("contact_bond_mixed_onset", 1.0, r["onset_measure"], 0.02,
                   f"onset at energy share B = {r['mode_share_B']:.3f} (bending)",
                   passed=r["n_broken"] == 1 and 0.2 < r["mode_share_B"] < 0.8, unit="1", **r)


def case_bond_mixed_energy(quick: bool = False) -> CaseResult:
    """Work dissipated by the bond opened and bent at once vs the Benzeggagh–Kenane
    G_c = G_n + (G_b − G_n) B^η of the energy share B at the onset."""
    r = cached(("bond_mixed",), _bond_mixed)
    return result("contact_bond_mixed_energy", r["gc_bk_nJ"], r["work_nJ"], 0.05,
                   f"G_n = {MIXED_LAW['normal_energy']:g}, G_b = "
                   f"{MIXED_LAW['bending_energy']:g} nJ, B = {r['mode_share_B']:.3f}",
                   passed=r["n_broken"] == 1 and 0.2 < r["mode_share_B"] < 0.8, unit="nJ", **r)
