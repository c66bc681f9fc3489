"""Contact cases (issue 3): crossed fibres pressed together and colliding (with and
without contact damping), self contact, parallel and end-to-end contact, the continuity
of the normal force across element boundaries, rigid planes and erosion, against exact
or equilibrium references. contact_collision_energy checks energy conservation of
undamped contact (damping_ratio = 0 on purpose); every other case runs with the
pipeline's defaults. The cases, what each compares and its tolerance:
``fibredyn verify --list``, the README's verification table and
docs/verification.md."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..bc import Fixed, NodalMotion, PointLoad, RigidBody
from ..contact.beam_contact import BeamContact, Friction, RigidPlane
from ..model import Model
from ..solver import CentralDifference, MassOptions, Simulation
from .harness import CaseResult, Probe, cached, result
from .setups import (
    LOAD,
    D,
    contact_forces,
    crossed_pair,
    fibre_nodes,
    pan_elastic,
    smooth,
    total_fn,
)


def _pressed_crossing():
    """(model, sim, contact): the crossed pair, A clamped at both ends, B held at its
    ends in x, z and all rotations and pressed onto A by LOAD (split over its two
    middle nodes, ramped over 0.2 µs), mass-damped."""
    model = crossed_pair()
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    mid = b[len(b) // 2 - 1: len(b) // 2 + 1]
    contact = BeamContact()
    sim = Simulation(
        model, CentralDifference(damping=100.0), contact=[contact],
        constraints=[Fixed([a[0], a[-1]], name="A"),
                     NodalMotion([b[0], b[-1]], dofs=("x", "z", "rx", "ry", "rz"), name="B")],
        loads=[PointLoad(mid, "y", -0.5 * LOAD, history=lambda t: smooth(t, 0.0, 0.2))],
        failure=False, history_every=200)
    return model, sim, contact


# ---------------------------------------------------------------------------- 1. press
def _press_run(quick: bool) -> dict:
    """Crossed fibres: A clamped at both ends, B held at its ends in x, z and all
    rotations (free in y) and pressed onto A by LOAD (split over its two middle
    nodes, ramped), mass-damped to rest."""
    model, sim, contact = _pressed_crossing()
    sim.run(t_end=0.8 if quick else 1.2)
    h = sim.histories()
    c = contact.contacts()
    return {"reaction": float(h["A.fy"][-1]), "pen": float(-c["gap"].min()) if c["gap"].size
            else 0.0, "n_contacts": int(c["gap"].size), "fn": float(c["fn"].sum()),
            "ke": float(h["kinetic"][-1]), "dt": sim.dt}


def case_press_reaction(quick: bool = False) -> CaseResult:
    """Crossed fibres pressed together by 0.01 mN and damped to rest: the support
    reaction of the lower fibre equals the load."""
    r = cached(("press", quick), lambda: _press_run(quick))
    return result("contact_press_reaction", LOAD, r["reaction"], 0.01,
                   f"A clamped–clamped, B pressed at x = 0.2 µm (70 % of A's element) by "
                   f"{LOAD} mN; {r['n_contacts']} contact(s), ΣFn = {r['fn']:.6g} mN, "
                   f"KE at the end {r['ke']:.2g} nJ", unit="mN", **r)


def case_press_penetration(quick: bool = False) -> CaseResult:
    """Same run: the largest penetration is below 5 % of the fibre diameter with the
    default penalty stiffness."""
    r = cached(("press", quick), lambda: _press_run(quick))
    rel = r["pen"] / D
    return result("contact_press_penetration", 0.0, rel, 0.05,
                   f"penetration {r['pen']:.4g} µm / D = {rel:.2%} at {LOAD} mN "
                   f"(default penalty, penalty_scale = 1); rel_error = penetration / D",
                   rel_error=rel, unit="1", **r)


# ---------------------------------------------------------------------------- 3. collision
class _AlignedEnergy:
    """Output recording, every step, ``KE + U + E_c`` at one time level t_n.

    In :meth:`Simulation.step` the kinetic energy of the step is the one at t_n
    (mean of the half-step values n ∓ ½) while ``strain`` and ``contact_stored`` are
    already those at t_{n+1} (computed after the position update): the raw histories
    ``kinetic``, ``strain``, ``contact_stored`` pair them one step apart, which with
    contact (a stiff spring, ω·dt ≈ 1) shows up as a spurious energy swing
    (``energy_error`` pairs them correctly). Here U and E_c of the previous step are
    paired with the KE of the current one.
    """

    def __init__(self) -> None:
        self._prev: tuple[float, float] | None = None
        self.t: list[float] = []
        self.e: list[float] = []

    def maybe_record(self, sim: Simulation, force: bool = False) -> None:
        en = sim.state.energy
        if self._prev is not None and not force:
            self.t.append(sim.state.t - sim.dt)
            self.e.append(en["kinetic"] + self._prev[0] + self._prev[1])
        self._prev = (en["strain"], en["contact_stored"])


#: launch speed (m/s) and release time (µs) of the collision cases
_LAUNCH_SPEED, _LAUNCH_RELEASE = 2.0, 0.005


def _launched_collision(quick: bool, xc: float, damping_ratio: float | None):
    """(model, B's nodes, contact, aligned energy, run simulation): two free crossed
    fibres 0.02 µm apart, B launched at 2 m/s towards A until t = 0.005 µs, then free;
    frictionless contact with ``damping_ratio`` (None = the pipeline's default)."""
    model = crossed_pair(xc=xc, gap=0.02)
    b = fibre_nodes(model, 1)
    contact = (BeamContact(mode="frictionless") if damping_ratio is None
               else BeamContact(mode="frictionless", damping_ratio=damping_ratio))
    energy = _AlignedEnergy()
    sim = Simulation(model, CentralDifference(damping=0.0), contact=[contact],
                     constraints=[NodalMotion(b, dofs="y", velocity=-_LAUNCH_SPEED,
                                              until=_LAUNCH_RELEASE, name="launch")],
                     failure=False, history_every=5, outputs=[energy])
    sim.run(t_end=0.06 if quick else 0.1)
    return model, b, contact, energy, sim


def _collision_run(quick: bool, xc: float = 0.2) -> dict:
    """Two free crossed fibres 0.02 µm apart; B is launched at 2 m/s towards A (its
    y velocity prescribed until t = 0.005 µs, then released) and bounces off
    (frictionless contact, no contact or mass damping)."""
    v0, t_rel = _LAUNCH_SPEED, _LAUNCH_RELEASE
    model, b, contact, energy, sim = _launched_collision(quick, xc, damping_ratio=0.0)
    t = np.asarray(energy.t)
    e = np.asarray(energy.e)
    free = t > t_rel + 2 * sim.dt
    e0 = float(e[free][0])
    drift = float(np.max(np.abs(e[free] - e0)) / e0)
    h = sim.histories()
    eh = h["kinetic"] + h["strain"] + h["contact_stored"]
    fh = h["time"] > t_rel + 2 * sim.dt
    p_y = float((sim.m * sim.state.v[:, 1]).sum())
    p0 = -float(sim.m[b].sum()) * v0
    return {"drift": drift, "e0": e0, "ke_launch": 0.5 * float(sim.m[b].sum()) * v0**2,
            "e_end": float(e[-1] / e0), "max_stored": float(h["contact_stored"].max()),
            "history_drift": float(np.max(np.abs(eh[fh] - eh[fh][0])) / eh[fh][0]),
            "momentum_error": abs(p_y - p0) / abs(p0), "contacts_at_end": int(contact.n_active),
            "solver_energy_error": float(np.max(h["energy_error"][fh])),
            "vy_b": float(sim.state.v[b, 1].mean()),
            "vy_a": float(sim.state.v[fibre_nodes(model, 0), 1].mean())}


def case_collision_energy(quick: bool = False) -> CaseResult:
    """Frictionless, undamped collision of two free crossed fibres (2 m/s): the
    total energy KE + strain + contact stored (at one time level) stays within 2 %
    of its initial value; momentum is conserved and the fibres separate."""
    r = cached(("collision", quick), lambda: _collision_run(quick))
    ok = r["momentum_error"] < 1e-6 and r["contacts_at_end"] == 0
    return result("contact_collision_energy", 0.0, r["drift"], 0.02,
                   f"E0 = {r['e0']:.4g} nJ (½mv² = {r['ke_launch']:.4g}); E_end/E0 = "
                   f"{r['e_end']:.4f}; peak contact energy {r['max_stored']:.3g} nJ; after: "
                   f"v_y(B) = {r['vy_b']:.3g}, v_y(A) = {r['vy_a']:.3g} m/s; momentum error "
                   f"{r['momentum_error']:.1e}; solver energy_error {r['solver_energy_error']:.2g}; "
                   f"the raw histories kinetic + strain + contact_stored (KE at t_n, U and E_c "
                   f"at t_n+1) swing {r['history_drift']:.1%}",
                   rel_error=r["drift"], passed=ok, unit="1", **r)


# ---------------------------------------------------------------------------- 4. self contact
def self_contact_shapes() -> dict[str, np.ndarray]:
    """Polylines of single fibres that must not touch themselves (D = 0.6 µm)."""
    out = {"straight_1um": np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]])}
    R = D  # bend radius equal to the diameter: as tight as a real fibre gets
    th = np.linspace(0.0, 1.5 * np.pi, 400)
    out["arc_R=D_270deg"] = np.stack([R * np.cos(th), R * np.sin(th), 0.0 * th], 1)
    th = np.linspace(0.0, 4.0 * np.pi, 800)  # two turns, pitch 1 µm > D
    out["helix_R=D_pitch1"] = np.stack([R * np.cos(th), th / (2 * np.pi) * 1.0,
                                        R * np.sin(th)], 1)
    # 1 µm elements bent by 90° at every node (a square corner after each element)
    out["zigzag_90deg_1um"] = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0], [2, 2, 0],
                                        [3, 2, 0], [3, 3, 0]], dtype=float)
    return out


def _no_false_contacts() -> dict:
    mat = pan_elastic()
    counts = {}
    fmax = 0.0
    for name, pts in self_contact_shapes().items():
        m = Model()
        el = 1.0 if name.endswith("1um") else 0.1
        m.add_fibre(pts, D, mat, element_length=None if name.startswith("zigzag") else el)
        f, c = contact_forces(m, BeamContact())
        counts[name] = int(c.n_active)
        fmax = max(fmax, float(np.abs(f).max()))
    return {"counts": counts, "fmax": fmax}


def case_self_no_false(quick: bool = False) -> CaseResult:
    """A straight fibre, a fibre bent to radius D, a coil of pitch 1 µm and a fibre
    with 90° kinks at every node of 1 µm elements have no self contact."""
    r = _no_false_contacts()
    n = sum(r["counts"].values())
    return result("contact_self_no_false", 0.0, float(n), 0.0,
                   f"contacts per shape {r['counts']}, max |f_con| {r['fmax']:.3g}; "
                   f"rel_error = number of contacts", rel_error=float(n),
                   passed=r["fmax"] == 0.0, unit="1", **r)


def hairpin(arm: float = 4.0, element: float = 0.2) -> Model:
    """A fibre folded back on itself: two straight arms along +x at y = 0 and y = D
    (touching) joined by a semicircle of centreline radius D/2 at x = 0."""
    R = 0.5 * D
    th = np.linspace(-0.5 * np.pi, -1.5 * np.pi, 60)
    bend = np.stack([R * np.cos(th), R + R * np.sin(th), 0.0 * th], 1)
    pts = np.vstack([[[arm, 0.0, 0.0]], bend, [[arm, D, 0.0]]])
    m = Model()
    m.add_fibre(pts, D, pan_elastic(), element_length=element)
    return m


def _fold_run(quick: bool) -> dict:
    model = hairpin()
    tips = model.fibre_end_nodes()[0]
    hist = lambda t: smooth(t, 0.0, 0.3)  # noqa: E731
    contact = BeamContact(mode="frictionless")
    sim = Simulation(model, CentralDifference(damping=30.0), contact=[contact],
                     loads=[PointLoad([tips[0]], "y", LOAD, history=hist),
                            PointLoad([tips[1]], "y", -LOAD, history=hist)],
                     failure=False, mass=MassOptions(target_dt=2e-4), history_every=500)
    sim.run(t_end=1.0 if quick else 1.5)
    c = contact.contacts()
    fib = model.fibre
    same = fib[c["i"]] == fib[c["j"]]
    return {"fn": float(c["fn"].sum()), "n": int(c["fn"].size), "all_self": bool(same.all()),
            "ke": float(sim.state.energy["kinetic"]),
            "arc_gap_min": float(np.min(np.abs(c["i"] - c["j"]))) if c["fn"].size else 0.0}


def case_self_fold(quick: bool = False) -> CaseResult:
    """A hairpin (fibre folded back, arms touching) pinched at its tips by ±0.01 mN:
    the self-contact force between its arms balances the pinch."""
    r = cached(("fold", quick), lambda: _fold_run(quick))
    return result("contact_self_fold", LOAD, r["fn"], 0.02,
                   f"{r['n']} self-contact pairs (0.2 µm elements), ΣFn = {r['fn']:.5g} mN",
                   passed=r["all_self"] and r["n"] > 0, unit="mN", **r)


# ---------------------------------------------------------------------------- 5. parallel etc.
def _parallel_run(quick: bool) -> dict:
    """B (3 µm, 0.75 µm elements) lies parallel on A (10 µm, 1 µm elements, fixed),
    pressed by N as a rigid body (free in y) and slid along x across A's and its own
    element boundaries (frictionless)."""
    mat = pan_elastic()
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), D, mat, element_length=1.0)
    m.add_fibre(np.array([[2.2, D, 0.0], [5.2, D, 0.0]]), D, mat, element_length=0.75)
    a = fibre_nodes(m, 0)
    b = fibre_nodes(m, 1)
    contact = BeamContact(mode="frictionless")
    dt = Simulation(m, CentralDifference(), failure=False).dt
    t_set = 3000 * dt
    v = 0.25
    slide = 1.2 if quick else 2.2
    vel = lambda t: v * smooth(t, t_set, t_set + 0.4)  # noqa: E731
    probe = Probe(lambda s: (total_fn(s), bool(np.isfinite(s.state.f_con).all())), every=1)
    sim = Simulation(m, CentralDifference(), contact=[contact],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"x": vel, "z": 0.0, "rx": 0.0, "ry": 0.0,
                                                "rz": 0.0}, name="B")],
                     loads=[PointLoad(b, "y", -LOAD / len(b),
                                      history=lambda t: smooth(t, 0.0, 1500 * dt))],
                     failure=False, history_every=50, outputs=[probe])
    sim.run(t_end=t_set + 0.4 + slide / v)
    t, pv = probe.arrays()
    moving = t > t_set
    fn = pv[moving, 0]
    return {"dev": float(np.max(np.abs(fn - LOAD)) / LOAD), "finite": bool(pv[:, 1].all()),
            "fn_min": float(fn.min()), "fn_max": float(fn.max()),
            "slid": float(sim.histories()["B.ux"][-1])}


def case_parallel_sliding(quick: bool = False) -> CaseResult:
    """Two parallel fibres lying on each other, one (pressed by 0.01 mN) slid slowly
    (0.25 m/s) along the other across element boundaries: the total normal contact
    force stays within 5 % of the load at every step, and is finite."""
    r = cached(("parallel", quick), lambda: _parallel_run(quick))
    return result("contact_parallel_sliding", 0.0, r["dev"], 0.05,
                   f"ΣFn in [{r['fn_min']:.5g}, {r['fn_max']:.5g}] mN over {r['slid']:.2f} µm "
                   f"of sliding (every step); rel_error = max |ΣFn − N| / N",
                   rel_error=r["dev"], passed=r["finite"], unit="1", **r)


def _end_to_end_run(quick: bool) -> dict:
    """Collinear fibres end to end: A (3 µm) fixed, B (3 µm) a rigid body free along
    x, pushed into A's end by F (damped)."""
    mat = pan_elastic()
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]]), D, mat, element_length=1.0)
    m.add_fibre(np.array([[3.0 + D + 0.01, 0.0, 0.0], [6.0 + D + 0.01, 0.0, 0.0]]), D, mat,
                element_length=1.0)
    a = fibre_nodes(m, 0)
    b = fibre_nodes(m, 1)
    contact = BeamContact()
    sim = Simulation(m, CentralDifference(), contact=[contact],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"y": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0,
                                                "rz": 0.0}, name="B")],
                     loads=[PointLoad([b[-1]], "x", -LOAD, history=lambda t: smooth(t, 0, 0.1))],
                     failure=False, history_every=200)
    sim.run(t_end=0.4 if quick else 0.6)
    h = sim.histories()
    c = contact.contacts()
    return {"reaction": float(h["A.fx"][-1]), "finite": bool(np.isfinite(sim.state.f_con).all()),
            "n": int(c["fn"].size), "pen": float(-c["gap"].min()) if c["fn"].size else 0.0,
            "fy": float(np.abs(h["A.fy"]).max())}


def case_end_to_end(quick: bool = False) -> CaseResult:
    """Collinear fibres pushed end to end by 0.01 mN: the support reaction equals the
    push, with no lateral force (the contact normal is the common axis)."""
    r = cached(("e2e", quick), lambda: _end_to_end_run(quick))
    return result("contact_end_to_end", LOAD, abs(r["reaction"]), 0.01,
                   f"{r['n']} contact(s), penetration {r['pen']:.3g} µm, max |lateral "
                   f"reaction| {r['fy']:.2g} mN", passed=r["finite"] and r["fy"] < 1e-3 * LOAD,
                   unit="mN", **r)


def _sweep(geometry: Callable[[float], Sequence[tuple[Any, float]]],
           offsets: np.ndarray) -> np.ndarray:
    """(K, 4) rows ``[offset, ΣFx, ΣFy, n_contacts]`` on the second fibre for each offset."""
    mat = pan_elastic()
    rows = []
    for o in offsets:
        m = Model()
        for pts, el in geometry(float(o)):
            m.add_fibre(np.asarray(pts, dtype=float), D, mat, element_length=el)
        f, c = contact_forces(m, BeamContact(mode="frictionless"))
        b = fibre_nodes(m, 1)
        rows.append([o, f[b, 0].sum(), f[b, 1].sum(), c.n_active])
    return np.array(rows)


#: fixed penetration of the continuity sweeps, µm
SWEEP_PEN = 0.01


def crossing_sweep(n: int = 101) -> np.ndarray:
    """B across A (perpendicular) at penetration SWEEP_PEN, swept along A over one
    element and its node at x = 3 (x from 2.5 to 3.5)."""
    geo = lambda o: [([[0, 0, 0], [6, 0, 0]], 1.0),  # noqa: E731
                     ([[2.5 + o, D - SWEEP_PEN, -2], [2.5 + o, D - SWEEP_PEN, 2]], 1.0)]
    return _sweep(geo, np.linspace(0.0, 1.0, n))


def parallel_sweep(n: int = 101) -> np.ndarray:
    """B (3 µm) parallel on A (10 µm), both of 1 µm elements, at penetration SWEEP_PEN,
    swept along A by 1 µm starting with B's nodes exactly on A's (x = 3, 4, 5, 6) —
    the configuration two fibres resampled alike and laid side by side start in."""
    geo = lambda o: [([[0, 0, 0], [10, 0, 0]], 1.0),  # noqa: E731
                     ([[3.0 + o, D - SWEEP_PEN, 0], [6.0 + o, D - SWEEP_PEN, 0]], 1.0)]
    return _sweep(geo, np.concatenate([[0.0, 1e-6, 1e-3], np.linspace(0.01, 1.0, n - 3)]))


def case_crossing_continuity(quick: bool = False) -> CaseResult:
    """At a fixed penetration of a perpendicular crossing, the total normal force
    does not depend on where along A the contact is — also not near and at A's node
    (the contact point passing from one element to the next)."""
    r = crossing_sweep(41 if quick else 101)
    ref = float(r[0, 2])  # contact at A's element midpoint
    dev = float(np.max(np.abs(r[:, 2] - ref)) / ref)
    k = int(np.argmax(np.abs(r[:, 2] - ref)))
    return result("contact_crossing_continuity", 0.0, dev, 0.02,
                   f"ΣFy at mid-element {ref:.5g} mN; worst {r[k, 2]:.5g} mN with "
                   f"{int(r[k, 3])} contacts at x = {2.5 + r[k, 0]:.3f} (A's node at x = 3); "
                   f"rel_error = max |ΣFy − ΣFy(mid)| / ΣFy(mid)", rel_error=dev,
                   n_contacts=sorted({int(v) for v in r[:, 3]}), unit="1")


def case_parallel_continuity(quick: bool = False) -> CaseResult:
    """At a fixed penetration, a parallel fibre lying on another gets the same total
    normal force wherever its element boundaries are relative to the other's (the
    line contact is not counted per element pair)."""
    r = parallel_sweep(41 if quick else 101)
    mean = float(np.mean(r[:, 2]))
    dev = float((r[:, 2].max() - r[:, 2].min()) / mean)
    return result("contact_parallel_continuity", 0.0, dev, 0.05,
                   f"ΣFy between {r[:, 2].min():.5g} and {r[:, 2].max():.5g} mN "
                   f"({int(r[:, 3].min())}–{int(r[:, 3].max())} contact pairs) over 1 µm "
                   f"of offset; aligned nodes (offset 0): {r[0, 2]:.5g} mN with "
                   f"{int(r[0, 3])} pairs, offset 1e-6 µm: {r[1, 2]:.5g} mN with "
                   f"{int(r[1, 3])}; rel_error = (max − min) / mean", rel_error=dev, unit="1")


# ---------------------------------------------------------------------------- rigid plane
def _plane_run(quick: bool) -> dict:
    mat = pan_elastic()
    m = Model()
    m.add_fibre(np.array([[0.0, 0.5 * D, 0.0], [6.0, 0.5 * D, 0.0]]), D, mat,
                element_length=1.0)
    plane = RigidPlane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), friction=Friction())
    nodes = np.arange(m.n_nodes)
    sim = Simulation(m, CentralDifference(damping=100.0), contact=[plane],
                     loads=[PointLoad(nodes, "y", -LOAD / len(nodes),
                                      history=lambda t: smooth(t, 0.0, 0.2))],
                     failure=False, history_every=500)
    sim.run(t_end=0.8 if quick else 1.2)
    force = float(sim.state.f_con[:, 1].sum())
    pen = float(np.max(0.5 * D - sim.state.x[:, 1]))
    return {"force": force, "pen": pen, "n": int(plane.n_active),
            "ke": float(sim.state.energy["kinetic"])}


def case_rigid_plane(quick: bool = False) -> CaseResult:
    """A fibre lying on a rigid plane (the substrate), pressed onto it by 0.01 mN
    spread over its nodes: the plane's contact force equals the load."""
    r = cached(("plane", quick), lambda: _plane_run(quick))
    return result("contact_rigid_plane", LOAD, r["force"], 0.01,
                   f"{r['n']} nodes in contact, max penetration {r['pen']:.3g} µm "
                   f"({r['pen'] / D:.2%} of D)", passed=r["pen"] < 0.05 * D, unit="mN", **r)


# ---------------------------------------------------------------------------- erosion
def _erosion_run(quick: bool) -> dict:
    """The press run's crossing; after it is at rest, A's element under the contact is
    eroded: from then on it has no contact (B falls through it)."""
    model, sim, contact = _pressed_crossing()
    sim.run(t_end=0.5)
    c = contact.contacts()
    e = int(c["i"][np.argmax(c["fn"])])
    before = float(c["fn"].sum())
    sim.state.es["active"][e] = False
    worst = 0.0
    seen = False
    for _ in range(20):
        sim.run(n_steps=10)
        c = contact.contacts()
        on_e = (c["i"] == e) | (c["j"] == e)
        seen |= bool(on_e.any())
        worst = max(worst, float(np.abs(c["fn"][on_e]).sum()))
    return {"element": e, "fn_before": before, "fn_from_eroded": worst, "listed": seen,
            "fn_after": float(c["fn"].sum())}


def case_erosion(quick: bool = False) -> CaseResult:
    """An eroded element leaves contact: after A's element under a pressed crossing
    is deactivated, no contact force involves it."""
    r = cached(("erosion", quick), lambda: _erosion_run(quick))
    return result("contact_erosion", 0.0, r["fn_from_eroded"], 0.0,
                   f"element {r['element']} carried {r['fn_before']:.4g} mN before erosion; "
                   f"afterwards contact force on it {r['fn_from_eroded']:.3g} mN over 200 "
                   f"steps; rel_error = that force (mN)", rel_error=r["fn_from_eroded"],
                   passed=r["fn_before"] > 0 and not r["listed"], unit="mN", **r)


# ---------------------------------------------------------------------------- damping
def _damped_collision(quick: bool) -> dict:
    """The collision of :func:`_collision_run` with the default contact damping
    (frictionless): the kinetic energy lost is booked as ``contact_damping_work``,
    none as ``friction_work``."""
    t_rel = _LAUNCH_RELEASE
    _, _, contact, energy, sim = _launched_collision(quick, 0.2, damping_ratio=None)
    h = sim.histories()
    free = h["time"] > t_rel + 2 * sim.dt
    # KE + U + E_c at one time level (see _AlignedEnergy); E_c = 0 once released
    t = np.asarray(energy.t)
    e = np.asarray(energy.e)[t > t_rel + 2 * sim.dt]
    return {"e0": float(e[0]), "e_end": float(e[-1]),
            "contact_damping_work": float(h["contact_damping_work"][-1] -
                                          h["contact_damping_work"][free][0]),
            "friction_work": float(h["friction_work"][-1]),
            "contacts_at_end": int(contact.n_active),
            "energy_error": float(np.max(h["energy_error"][free]))}


#: tolerance of contact_damping_energy: the dashpot work is booked as c·v_n²·Δt with
#: the last half step's velocity, which over-estimates the dissipation of an impact
#: lasting a few steps (here by ≈ 6 %); in sustained contact the velocity changes
#: little per step and the estimate is close
DAMPING_ENERGY_TOL = 0.08


def case_damping_energy(quick: bool = False) -> CaseResult:
    """Frictionless collision with the default normal contact damping: the energy the
    fibres lose (KE + U + E_c at one time level, before minus after, the contact
    released) is booked as ``contact_damping_work``; ``friction_work`` stays 0 and the
    solver's energy balance closes to 2 %."""
    r = cached(("damped_collision", quick), lambda: _damped_collision(quick))
    lost = r["e0"] - r["e_end"]
    ok = (r["friction_work"] == 0.0 and r["contacts_at_end"] == 0 and lost > 0
          and r["energy_error"] < 0.02)
    return result("contact_damping_energy", lost, r["contact_damping_work"],
                   DAMPING_ENERGY_TOL,
                   f"energy lost {lost:.4g} nJ of {r['e0']:.4g} nJ; contact_damping_work "
                   f"{r['contact_damping_work']:.4g} nJ (c·v_n²·Δt at the last half step's "
                   f"velocity); friction_work {r['friction_work']:.3g} nJ; max solver "
                   f"energy_error {r['energy_error']:.2g}", passed=ok, unit="nJ", **r)
