"""Friction cases: steady and slow sliding of crossed fibres against eq. (1) of the
seed paper, the energy balance of sliding, the stick spring across an element boundary,
and the capstan law of a fibre wrapped over a fibre or a rigid sphere (issue 12)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..bc import Fixed, NodalMotion, PointLoad, RigidBody
from ..contact import beam_contact as _beam_contact
from ..contact.beam_contact import BeamContact, Friction, RigidSphere
from ..contact.settings import DEFAULT_FRICTION_MOMENTS
from ..model import Model
from ..network.spec import NetworkConfig
from ..solver import CentralDifference, MassOptions, Simulation
from .harness import CaseResult, Probe, cached, result
from .references import capstan_ratio
from .setups import (
    LOAD,
    crossed_pair,
    fibre_nodes,
    pan_elastic,
    penalty_stiffness,
    smooth,
    total_fn,
)


# ---------------------------------------------------------------------------- 2. friction
def _slide_run(dc: float, v: float, slide: float, mass_dt: float | None = None,
               x0: float = 0.0, fs: float = 1.0, fd: float = 0.7,
               mode: str = "frictional", length_b: float = 3.0) -> dict:
    """A fixed rigidly (all nodes); B a rigid body crossing it, pressed by N = LOAD
    (free in y) and pulled along A (x) at speed ``v`` after a settling stage, for
    ``slide`` µm. Returns histories of the pulling reaction and the energies."""
    model = crossed_pair(xc=x0, length_b=length_b)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    contact = BeamContact(mode=mode, friction=Friction(fs=fs, fd=fd, dc=dc))
    mass = MassOptions(target_dt=mass_dt) if mass_dt else None
    sim0 = Simulation(model, CentralDifference(), failure=False, mass=mass)
    dt = sim0.dt
    t_load = 1500 * dt
    t_set = 3000 * dt
    t_ramp = max(0.1 * slide / v, 200 * dt) if v > 0 else 0.0

    def vel(t: float) -> float:
        return v * smooth(t, t_set, t_set + t_ramp)

    body = RigidBody(b, {"x": vel, "z": 0.0, "rx": 0.0, "ry": 0.0, "rz": 0.0}, name="B")
    probe = Probe(lambda s: (s.state.t, total_fn(s), s.energy_error()), every=10)
    sim = Simulation(model, CentralDifference(), contact=[contact],
                     constraints=[Fixed(a, name="A"), body],
                     loads=[PointLoad(b, "y", -LOAD / len(b),
                                      history=lambda t: smooth(t, 0.0, t_load))],
                     failure=False, mass=mass, history_every=20, outputs=[probe])
    t_end = t_set + t_ramp + slide / v
    sim.run(t_end=t_end)
    h = sim.histories()
    _, pv = probe.arrays()
    return {"t": h["time"], "fx": h["B.fx"], "ux": h["B.ux"], "uy": h["B.uy"],
            "afy": h["A.fy"], "err": h["energy_error"], "t_set": t_set, "t_ramp": t_ramp,
            "probe_t": pv[:, 0], "probe_fn": pv[:, 1], "probe_err": pv[:, 2], "dt": sim.dt,
            "friction_work": float(h["friction_work"][-1]),
            "contact_work": float(h["contact_work"][-1]),
            "energy_error": sim.energy_error()}


def _dynamic_slide(quick: bool) -> dict:
    return _slide_run(dc=100.0, v=0.2, slide=1.2 if quick else 2.2)


def case_friction_dynamic(quick: bool = False) -> CaseResult:
    """A fibre pulled along another at 0.2 m/s under N = 0.01 mN with the paper's
    DC = 100 s/m (DC·v = 20, μ → FD): the mean pulling force in steady sliding is
    FD·N; it slides over A's element boundaries (nodes at x = 0.5, 1.5 µm)."""
    r = cached(("slide_dyn", quick), lambda: _dynamic_slide(quick))
    ref = 0.7 * LOAD
    steady = r["ux"] > 0.1
    fx = r["fx"][steady]
    mean = float(fx.mean())
    dev = float(np.max(np.abs(fx - ref)) / ref)
    sliding = r["probe_t"] > r["t_set"]
    fn = r["probe_fn"][sliding]
    return result("contact_friction_dynamic", ref, mean, 0.03,
                   f"mean of {fx.size} history intervals with u_x > 0.1 µm (sliding "
                   f"{r['ux'][-1]:.2f} µm); largest interval deviation {dev:.1%} "
                   f"(element-boundary crossings); ΣFn in [{fn.min():.4g}, {fn.max():.4g}] mN",
                   max_interval_deviation=dev, fn_min=float(fn.min()), fn_max=float(fn.max()),
                   unit="mN")


def _static_slide(quick: bool) -> dict:
    return _slide_run(dc=100.0, v=5e-4, slide=0.02 if quick else 0.03, mass_dt=2e-3)


def case_friction_static(quick: bool = False) -> CaseResult:
    """Slow pulling (5e-4 m/s, DC·v = 0.05, paper's DC = 100 s/m): the pulling force
    peaks at μ(v)·N, eq. (1) at the pulling speed (μ(v) = FD + (FS − FD)·exp(−0.05) =
    0.9854; quasi-static, mass scaled to dt = 2e-3 µs); the tolerance (0.5 %) is a third
    of the gap to FS·N, so that a friction without its velocity dependence fails."""
    r = cached(("slide_static", quick), lambda: _static_slide(quick))
    peak = float(np.max(r["fx"]))
    mu_v = 0.7 + 0.3 * math.exp(-100.0 * 5e-4)
    return result("contact_friction_static", mu_v * LOAD, peak, 0.005,
                   f"peak pulling force / N = {peak / LOAD:.4f}; eq. (1) at the pulling "
                   f"speed gives μ = {mu_v:.4f} (FS·N would be {(1.0 / mu_v - 1):.2%} above)",
                   mu_at_v=mu_v, unit="mN")


def case_sliding_energy(quick: bool = False) -> CaseResult:
    """The dynamic-friction run closes the solver's energy balance: contact stored
    energy and friction dissipation are in it."""
    r = cached(("slide_dyn", quick), lambda: _dynamic_slide(quick))
    settled = r["t"] >= r["t_set"]
    err = float(np.max(r["err"][settled]))
    return result("contact_sliding_energy", 0.0, err, 0.01,
                   f"max energy_error once the normal load is applied and settled (before, "
                   f"the balance's scale is ~0); friction work {r['friction_work']:.4g} "
                   f"nJ, contact work {r['contact_work']:.4g} nJ", rel_error=err, unit="1")


# ---------------------------------------------------------------------------- friction history
def _stick_run(quick: bool) -> dict:
    """A fixed; B a rigid body crossing it 0.002 µm before A's node at x = 0.5, pressed
    by N and pushed along x by T = 0.5·FS·N, with the pipeline's contact defaults (the
    elastic stick displacement T/k_t ≈ 0.0055 µm with k_t = k_n carries the contact
    point across the node). The tangential spring has no damping, so B oscillates
    about its equilibrium: the displacement is averaged over the last 3000 steps."""
    model = crossed_pair(xc=0.498, length_b=3.0)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    contact = BeamContact(friction=Friction(fs=1.0, fd=0.7, dc=100.0))
    mass = MassOptions(target_dt=1e-3)
    dt = Simulation(model, CentralDifference(), failure=False, mass=mass).dt
    T = 0.5 * LOAD
    hn = lambda t: smooth(t, 0.0, 1000 * dt)  # noqa: E731
    ht = lambda t: smooth(t, 2000 * dt, 6000 * dt)  # noqa: E731
    x_b0 = float(model.x0[b[0], 0])
    probe = Probe(lambda s: (float(s.state.x[b[0], 0]) - x_b0,
                              tuple(int(e) for e in s.contact[0].contacts()["i"]),
                              float(s.contact[0].contacts()["ft"].sum())), every=1)
    sim = Simulation(model, CentralDifference(), contact=[contact],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"z": 0.0, "rx": 0.0, "ry": 0.0, "rz": 0.0},
                                            name="B")],
                     loads=[PointLoad(b, "y", -LOAD / len(b), history=hn),
                            PointLoad(b, "x", T / len(b), history=ht)],
                     failure=False, mass=mass, history_every=1000, outputs=[probe])
    n_end = 9000 if quick else 12000
    sim.run(t_end=n_end * dt)
    kt = contact.tangential_ratio * penalty_stiffness(contact, sim, 0, model.n_elements - 1)
    ux = np.array([p[0] for p in probe.v])
    ft = np.array([p[2] for p in probe.v])
    elems = sorted({e for p in probe.v for e in p[1]})
    window = slice(-3000, None)
    return {"ux": float(ux[window].mean()), "ux_amplitude": float(np.ptp(ux[window]) / 2),
            "ft": float(ft[window].mean()), "u_el": T / kt, "kt": kt, "T": T,
            "elements": elems, "slip_limit": 0.7 * LOAD}


def case_stick_across_node(quick: bool = False) -> CaseResult:
    """A stuck crossing under a tangential load of half the slip limit, whose contact
    point is carried across an element boundary by the elastic stick displacement:
    the friction spring survives the change of element pair, so the final tangential
    displacement is the elastic one, T/k_t (a lost spring adds ≈ the distance to the
    node plus a second T/k_t)."""
    r = cached(("stick", quick), lambda: _stick_run(quick))
    crossed = len(r["elements"]) > 1
    return result("contact_stick_across_node", r["u_el"], r["ux"], 0.1,
                   f"mean u_x = {r['ux']:.4g} µm (oscillation ±{r['ux_amplitude']:.2g}) vs "
                   f"T/k_t = {r['u_el']:.4g} µm; mean friction {r['ft']:.4g} mN (T = "
                   f"{r['T']:.4g}); contact on A's elements {r['elements']} during the run "
                   f"(A's node between elements 3 and 4 at x = 0.5 µm)", passed=crossed,
                   unit="µm", **r)


# ---------------------------------------------------------------------------- capstan
#: friction of the capstan cases (issue 12): μ = FD = 0.3 in steady sliding (DC·v = 100)
CAPSTAN_FRICTION = (0.4, 0.3, 1e3)
#: drum: fixed fibre of radius R (µm) along z, or a fixed rigid sphere of radius R
CAPSTAN_R = 1.0
#: wrapped fibre: diameter (µm), element length (µm), straight legs (µm), held tension (mN)
CAPSTAN_D = 0.05
CAPSTAN_ELEMENT = 0.1
CAPSTAN_LEG = 1.0
CAPSTAN_T = 1e-3
#: pulling speed, µm/µs (= m/s)
CAPSTAN_V = 0.1


@dataclass(frozen=True)
class CapstanSetup:
    """A capstan set-up: drum radius R, wrapped fibre diameter D, its element length and
    straight legs (µm), held tension T (mN), pulling speed V (m/s), friction (FS, FD,
    DC) and mass scaling ``target_dt`` (µs, None: none)."""

    R: float
    D: float
    element: float
    leg: float
    T: float
    V: float
    friction: tuple[float, float, float]
    target_dt: float | None
    #: sliding distance (µm) and in quick mode: the ratio is the mean over its second
    #: half, which must be past the fibre's stretching under the growing tension
    slide: float = 0.6
    slide_quick: float = 0.4
    #: the drum fibre's half length and element length (µm): the wrap lies at the middle
    #: of an element; elements short against the drum's diameter would set the time
    #: step of the whole model
    drum_half: float = 2.5
    drum_element: float = 1.0


#: the thin fibre of the issue-12 cases: μ = 0.3, mass scaled to 1 ns
THIN = CapstanSetup(CAPSTAN_R, CAPSTAN_D, CAPSTAN_ELEMENT, CAPSTAN_LEG, CAPSTAN_T,
                    CAPSTAN_V, CAPSTAN_FRICTION, 1e-3)
#: the pipeline's fibre (D = 0.6 µm, 2 µm elements), the paper's friction (FS = 1.0,
#: FD = 0.7, DC = 100 s/m: μ = 0.700014 at 0.1 m/s) and no mass scaling, over a drum of
#: R = 30 µm (10 µm legs, so that the slide never pulls an end onto the drum), the drum
#: in one 6 µm element (so that the fibre sets the time step); 5 µm of sliding, also in
#: quick mode (after 2 µm the sliding has not settled: −9 %), since stretching the fibre
#: to the pull's tension alone takes ≈ 0.4 µm of the pull at θ = π. The wrap is
#: flexible, as the capstan law assumes: EI/(T ρ²) ≈ 0.013 at the held end (over a drum
#: of R = 10 µm, 0.12, the bending stiffness lifts the ratio 4.4 % above the law)
_NET = NetworkConfig()
assert isinstance(_NET.diameter, float)  # the pipeline's default: one diameter, not a draw
PIPELINE = CapstanSetup(30.0, _NET.diameter, _NET.element_length, 10.0, 0.01, 0.1,
                        (Friction().fs, Friction().fd, Friction().dc), None, 5.0, 5.0,
                        drum_half=3.0, drum_element=6.0)


def wrapped_fibre(theta: float, body: str = "fibre",
                  setup: CapstanSetup = THIN) -> tuple[Model, np.ndarray, np.ndarray]:
    """A PAN fibre (``setup``: by default D = CAPSTAN_D, 0.1 µm elements) wrapped by the
    angle ``theta`` (rad) in the x–y plane over a drum of radius R at the origin, with
    straight legs tangent to the wrap: the hold leg comes in along t0, the pull leg
    leaves along t1. ``body="fibre"``: the drum is a second fibre along z (D = 2R, 1 µm
    elements, the wrap at its mid-element); ``"sphere"``: no second fibre (a
    :class:`RigidSphere` is added by the caller). Returns (model, t0, t1)."""
    mat = pan_elastic()
    m = Model()
    # the nodes a little outside R + r, so that the elements' chords (whose middles
    # carry the contact) just touch the drum instead of starting inside it
    rho = (setup.R + 0.5 * setup.D) / math.cos(0.5 * setup.element / (setup.R + 0.5 * setup.D))
    ph0 = 0.5 * math.pi + 0.5 * theta
    ph1 = 0.5 * math.pi - 0.5 * theta
    phs = np.linspace(ph0, ph1, 400)
    arc = np.stack([rho * np.cos(phs), rho * np.sin(phs), np.zeros_like(phs)], axis=1)
    t0 = np.array([math.sin(ph0), -math.cos(ph0), 0.0])
    t1 = np.array([math.sin(ph1), -math.cos(ph1), 0.0])
    pts = np.vstack([arc[0] - setup.leg * t0, arc, arc[-1] + setup.leg * t1])
    m.add_fibre(pts, setup.D, mat, element_length=setup.element)
    if body == "fibre":
        h = setup.drum_half
        m.add_fibre(np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), 2.0 * setup.R, mat,
                    element_length=setup.drum_element)
    elif body != "sphere":
        raise ValueError(f"body = {body!r}: allowed 'fibre', 'sphere'")
    return m, t0, t1


def sliding_mu(setup: CapstanSetup) -> float:
    """μ of eq. (1) in steady sliding at the set-up's pulling speed V."""
    fs, fd, dc = setup.friction
    return Friction(fs=fs, fd=fd, dc=dc).mu(setup.V)


def capstan_reference(theta: float, body: str, mu: float | None = None,
                      setup: CapstanSetup = THIN,
                      moments: str = DEFAULT_FRICTION_MOMENTS) -> float:
    """T_pull/T_hold of steady sliding, :func:`fibredyn.verify.references.capstan_ratio`:
    e^{μθ}. Over a fibre with ``moments = "full"`` (every friction moment, the friction
    acting at the drum's surface, radius R, while the tension runs along the wrapped
    fibre's axis, R + r) e^{μθ·R/(R+r)}; with the default "torsion" the moment of the
    friction about the wrapped fibre's bending axis is not applied (it is about no
    fibre's own axis here), nor with "none": e^{μθ}. The rigid sphere's node contact
    applies the friction at the node (the fibre's axis): e^{μθ}. ``mu``: by default eq.
    (1) at the pulling speed, :func:`sliding_mu`."""
    mu = sliding_mu(setup) if mu is None else mu
    if body == "fibre" and moments == "full":
        return capstan_ratio(mu, theta, setup.R, setup.R + 0.5 * setup.D)
    return capstan_ratio(mu, theta)


def _capstan_run(theta: float, body: str, quick: bool, pull: bool = True,
                 pull_force: float | None = None, safety: float | None = None,
                 setup: CapstanSetup = THIN, contact_kw: dict | None = None,
                 damping: float = 0.0, rotary_scale: str | float = "auto") -> dict:
    """The wrapped fibre with the contact defaults of the pipeline (no damping or
    tangential setting given): held tension setup.T on the hold end (ramped), the
    fibre kept in its plane (z, rx, ry held). ``pull``: the pull end is pulled along t1
    at setup.V (smooth start) in steady sliding; T_pull is the reaction there.
    ``pull_force``: instead, a force (mN) on the pull end, ramped with the hold force
    (a stick test below the static limit). ``setup``: the geometry, friction and mass
    scaling (:data:`THIN`: mass scaled to dt = 1e-3 µs); ``safety`` of the integrator
    (None: the pipeline's default). For studies of the set-up (``bench/bench_capstan.py``;
    the cases use the defaults): ``contact_kw`` more :class:`BeamContact` arguments
    (e.g. ``damping_ratio``), ``damping`` the integrator's mass-proportional damping
    (1/µs), ``rotary_scale`` of :class:`MassOptions`. A pulled fibre over a fibre also
    returns ``wrap_speed`` (µm/µs, the middle node's mean speed along the wrap in the
    pull's sense over the steady window: V in steady sliding) and the state at the end:
    ``wrap_spin`` (|ω_z| rad/µs, median of the nodes on the drum), ``spin_kinematic``
    (V/ρ) and ``slip_fraction`` (median ft/(μ fn) of the contacts)."""
    fs, fd, dc = setup.friction
    integ = (CentralDifference(damping=damping) if safety is None
             else CentralDifference(safety=safety, damping=damping))
    model, t0, t1 = wrapped_fibre(theta, body, setup)
    n_thin = int(model.fibre_nodes[1])
    thin = np.arange(n_thin)
    fric = Friction(fs=fs, fd=fd, dc=dc)
    contact: list[BeamContact | RigidSphere] = (
        [BeamContact(friction=fric, **(contact_kw or {}))] if body == "fibre"
        else [RigidSphere((0.0, 0.0, 0.0), setup.R, friction=fric)])
    mass = MassOptions(target_dt=setup.target_dt, rotary_scale=rotary_scale)
    dt = Simulation(model, integ, failure=False, mass=mass).dt
    t_load = 500 * dt
    t_set = 1000 * dt
    t_ramp = 0.05 / setup.V
    slide = setup.slide_quick if quick else setup.slide
    ramp = lambda t: smooth(t, 0.0, t_load)  # noqa: E731
    cons: list = [NodalMotion(thin, dofs=("z", "rx", "ry"), name="plane")]
    loads = [PointLoad([0], "x", -setup.T * t0[0], history=ramp),
             PointLoad([0], "y", -setup.T * t0[1], history=ramp)]
    end = n_thin - 1
    if pull_force is None:
        def vel(t: float, c: float) -> float:
            return c * setup.V * smooth(t, t_set, t_set + t_ramp)
        cons += [NodalMotion([end], dofs="x", velocity=lambda t: vel(t, t1[0]), name="pull_x"),
                 NodalMotion([end], dofs="y", velocity=lambda t: vel(t, t1[1]), name="pull_y")]
        t_end = t_set + t_ramp + slide / setup.V
    else:
        loads += [PointLoad([end], "x", pull_force * t1[0], history=ramp),
                  PointLoad([end], "y", pull_force * t1[1], history=ramp)]
        t_end = (6000 if quick else 9000) * dt
    if body == "fibre":
        cons.append(Fixed(np.arange(n_thin, model.n_nodes), name="drum"))
    mid = n_thin // 2
    probe = Probe(lambda s: (s.state.t, float(s.state.x[mid, 0]), float(s.state.x[mid, 1])),
                   every=10)
    sim = Simulation(model, integ, contact=contact, constraints=cons,
                     loads=loads, failure=False, mass=mass, history_every=10, outputs=[probe])
    sim.run(t_end=t_end)
    h = sim.histories()
    out: dict = {"dt": sim.dt, "steps": sim.state.step, "n_contacts": int(contact[0].n_active),
                 "energy_error": sim.energy_error(),
                 "friction_work": float(h["friction_work"][-1]),
                 "contact_damping_work": float(h["contact_damping_work"][-1])}
    if pull_force is None:
        tp = h["pull_x.fx"] * t1[0] + h["pull_y.fy"] * t1[1]
        steady = h["time"] > t_end - 0.5 * slide / setup.V
        out.update(ratio=float(tp[steady].mean() / setup.T),
                   ratio_sd=float(tp[steady].std() / setup.T), slide=slide)
        if isinstance(contact[0], BeamContact):
            out.update(_wrap_state(sim, contact[0], n_thin, setup))
            # the middle node's mean speed along the wrap, in the pull's sense (clockwise
            # about z), over the steady window
            _, pv = probe.arrays()
            ang = np.unwrap(np.arctan2(pv[:, 2], pv[:, 1]))
            win = pv[:, 0] > t_end - 0.5 * slide / setup.V
            out["wrap_speed"] = float(-np.polyfit(pv[win, 0], ang[win], 1)[0]
                                      * (setup.R + 0.5 * setup.D))
    else:
        _, pv = probe.arrays()
        pt = pv[:, 0]
        # arc length the middle node moved along the wrap after the load is on
        ang = np.unwrap(np.arctan2(pv[:, 2], pv[:, 1]))
        rho = setup.R + 0.5 * setup.D
        s_arc = rho * (ang - ang[0])
        # held from 4 load ramps on (the loading's micro-slip has settled): creep =
        # change of the mean position from the first to the last tenth of that time
        on = pt >= 4 * t_load
        k = max(1, int(np.count_nonzero(on)) // 10)
        held = s_arc[on]
        out.update(creep=float(abs(held[-k:].mean() - held[:k].mean())),
                   travel=float(np.ptp(s_arc)), t_hold=float(pt[-1] - 4 * t_load))
        bc = contact[0]
        if isinstance(bc, BeamContact):
            kn = penalty_stiffness(bc, sim, 0, model.n_elements - 1)
            out["elastic_slip"] = float(fs * bc.contacts()["fn"].max() / (bc.tangential_ratio * kn))
    return out


def _wrap_state(sim: Simulation, bc: BeamContact, n_thin: int, setup: CapstanSetup) -> dict:
    """The pulled wrap at the end of a run (see :func:`_capstan_run`)."""
    x = sim.state.x[:n_thin]
    rad = np.hypot(x[:, 0], x[:, 1])
    rho = setup.R + 0.5 * setup.D
    on = rad < rho + 0.05
    spin = np.abs(sim.state.w[:n_thin, 2][on])
    c = bc.contacts()
    frac = c["ft"] / (c["mu"] * np.maximum(c["fn"], 1e-300)) if len(c["fn"]) else np.ones(1)
    return {"wrap_spin": float(np.median(spin)) if spin.size else math.nan,
            "spin_kinematic": setup.V / rho, "slip_fraction": float(np.median(frac))}


def _capstan_case(name: str, theta: float, body: str, quick: bool,
                  setup: CapstanSetup = THIN, open_finding: str = "") -> CaseResult:
    r = cached(("capstan", theta, body, quick, setup),
               lambda: _capstan_run(theta, body, quick, setup=setup))
    ref = capstan_reference(theta, body, setup=setup)
    fs, fd, dc = setup.friction
    plain = math.exp(sliding_mu(setup) * theta)
    return result(name, ref, r["ratio"], 0.03,
                   f"T_pull/T_hold in steady sliding (mean of the last {0.5 * r['slide']:.2g} µm "
                   f"of {r['slide']:.2g} µm at {setup.V} m/s, sd {r['ratio_sd']:.3f}); "
                   f"e^(μθ) = {plain:.4f} ({r['ratio'] / plain - 1:+.2%}); fibre D = "
                   f"{setup.D} µm, {setup.element} µm elements, drum R = {setup.R} µm, FS/FD/DC "
                   f"= {fs:g}/{fd:g}/{dc:g}, mass scaling "
                   f"{'to ' + format(setup.target_dt, 'g') + ' µs' if setup.target_dt else 'none'}"
                   f"; contact defaults (damping_ratio {_beam_contact.DEFAULT_DAMPING_RATIO}, "
                   f"tangential_ratio {_beam_contact.DEFAULT_TANGENTIAL_RATIO}, "
                   f"friction_moments {DEFAULT_FRICTION_MOMENTS})",
                   plain_capstan=plain, unit="1", open_finding=open_finding, **r)


#: the pipeline set-up with the time step halved by the drum's short elements: every
#: contact stiffer than the pipeline's for this fibre (k ∝ m/Δt²), as in a network
#: whose shortest element is shorter than the wrapped fibre's
PIPELINE_SHORT_DT = dataclasses.replace(PIPELINE, drum_half=2.5, drum_element=1.0)


def case_capstan_paper_pi(quick: bool = False) -> CaseResult:
    """The pipeline's fibre (D = 0.6 µm, 2 µm elements) wrapped by π over a fixed fibre of
    R = 30 µm, pulled 5 µm in steady sliding at 0.1 m/s with the paper's friction
    (FS = 1.0, FD = 0.7, DC = 100 s/m), no mass scaling, at the fibre's own time step:
    T_pull/T_hold follows the capstan law."""
    return _capstan_case("contact_capstan_paper_180", math.pi, "fibre", quick, PIPELINE)


def case_capstan_paper_short_dt(quick: bool = False) -> CaseResult:
    """As the case above, with the time step halved by the drum's 1 µm elements
    (1.9e-4 instead of 3.8e-4 µs), so that every contact is 4 times as stiff: the
    capstan law holds as well (with every friction moment, ``friction_moments = "full"``,
    it fell 59 % short here: docs/verification.md, "Friction moments")."""
    return _capstan_case("contact_capstan_paper_180_short_dt", math.pi, "fibre", quick,
                         PIPELINE_SHORT_DT)


def case_capstan_fibre_half_pi(quick: bool = False) -> CaseResult:
    """A thin flexible fibre (D = 0.05 µm) wrapped by π/2 over a fixed thick fibre, pulled in steady
    sliding at 0.1 m/s with μ = 0.3 (FS = 0.4, FD = 0.3, DC = 1e3 s/m; mass scaled to 1 ns),
    not the paper's friction: T_pull/T_hold follows the capstan law (see
    :func:`capstan_reference`)."""
    return _capstan_case("contact_capstan_fibre_90", 0.5 * math.pi, "fibre", quick)


def case_capstan_fibre_pi(quick: bool = False) -> CaseResult:
    """As :func:`case_capstan_fibre_half_pi`, wrapped by π."""
    return _capstan_case("contact_capstan_fibre_180", math.pi, "fibre", quick)


def case_capstan_sphere(quick: bool = False) -> CaseResult:
    """The thin fibre wrapped by π over a fixed rigid sphere along a great circle,
    pulled in steady sliding: T_pull/T_hold = e^{μθ}."""
    return _capstan_case("contact_capstan_sphere_180", math.pi, "sphere", quick)


#: the stick case's pull force as a fraction of the static limit's exponent: 0.7·FS =
#: 0.28, below the sliding limit FD = 0.3 too (the micro-slip while the load comes on
#: drops μ towards FD, so above FD a slip, once started, would not stop)
STICK_FRACTION = 0.7


def case_capstan_stick(quick: bool = False) -> CaseResult:
    """The fibre wrapped by π/2 over the fixed fibre, loaded by forces at both ends,
    T_pull = T_hold·e^{0.7·FS·θ} (below the static limit): it sticks — the
    wrap creeps, over the hold time, by less than the
    tangential spring's elastic slip FS·F_n/k_t (mean positions over the first and
    the last tenth of the hold time, from 4 load-ramp times on)."""
    theta = 0.5 * math.pi
    fs = CAPSTAN_FRICTION[0]
    t_pull = CAPSTAN_T * capstan_reference(theta, "fibre", STICK_FRACTION * fs)
    r = cached(("capstan_stick", quick),
                lambda: _capstan_run(theta, "fibre", quick, pull_force=t_pull))
    return result("contact_capstan_stick", 0.0, r["creep"], r["elastic_slip"],
                   f"T_pull/T_hold = {t_pull / CAPSTAN_T:.4f} ({STICK_FRACTION:g} of the static "
                   f"exponent); creep of the wrap's middle node {r['creep']:.3g} µm vs the "
                   f"elastic slip FS·F_n,max/k_t = {r['elastic_slip']:.3g} µm (the tolerance, "
                   f"µm; rel_error = creep, µm) over {r['t_hold']:.3g} µs held; travel "
                   f"while loading {r['travel']:.3g} µm", rel_error=r["creep"], unit="µm", **r)
