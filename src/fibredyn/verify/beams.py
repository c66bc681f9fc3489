"""Beam cases: axial waves, the cantilever's first frequency and energy balance in free
vibration, the elastica, the roll-up into a circle, objectivity under rigid rotations,
torsion and an irregular-mesh patch test of the co-rotational beams and the
central-difference solver, against closed-form or semi-analytic references of
:mod:`fibredyn.verify.references` (tolerances: :data:`TOLERANCES`).

Initial conditions: a case that starts from a deformed shape writes
``sim.state.x`` / ``sim.state.R`` before the first step (the solver has no
initial-condition API); the strain energy of that state is in the energy reference.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..bc import Fixed, NodalMotion, PointLoad
from ..materials import ElastoPlastic
from ..solver import CentralDifference, Simulation
from . import references as vr
from .harness import CaseResult, Probe, cached, result
from .setups import E_PAN, RHO_PAN, pan_elastic, straight_fibre

#: Pass tolerances (relative errors; for reference-0 cases the normalised measure of
#: the case's note). Those of the issue that asked for the suite are requirements.
TOLERANCES: dict[str, float] = {
    "axial_wave_speed": 0.02,
    "axial_wave_front": 0.02,
    "cantilever_frequency": 0.02,
    "elastica_1": 0.015,
    "elastica_3": 0.015,
    "elastica_deposition_damping": 0.015,
    "elastica_10": 0.015,
    "circle_rollup": 0.01,
    "energy_balance": 0.01,
    "energy_conservation": 0.01,
    "objectivity_static": 1e-9,
    "objectivity_spin": 1e-8,
    "torsion": 0.01,
    "axial_patch": 1e-3,
}


def _rot(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    """Rotation matrices (…, 3, 3) about the unit ``axis`` by ``angle`` (scalar or array)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    th = np.asarray(angle, dtype=np.float64)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    s = np.sin(th)[..., None, None]
    c = np.cos(th)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _section_props(D: float) -> tuple[float, float, float]:
    """A, I, J of a solid circle of diameter D."""
    A = math.pi * D * D / 4.0
    inertia = math.pi * D**4 / 64.0
    return A, inertia, 2.0 * inertia


def _upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times where ``y`` crosses zero upwards (linear interpolation)."""
    i = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def _period(t: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    """Mean period of an oscillation about zero and the number of periods it spans."""
    tc = _upward_crossings(t, y)
    if tc.size < 2:
        return math.nan, 0
    return float((tc[-1] - tc[0]) / (tc.size - 1)), int(tc.size - 1)


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _settle(sim: Simulation, watch: Callable[[Simulation], np.ndarray], chunk: float,
            tol: float, max_chunks: int, length: float = 1.0) -> tuple[bool, int]:
    """Run in chunks of ``chunk`` µs until ``watch(sim)`` changed by less than ``tol``
    over the last chunk *and* no node moves faster than ``tol / chunk`` (translations,
    and rotations times ``length``), so that a coincidental turning point of an
    oscillation is not taken for rest."""
    prev = np.asarray(watch(sim), dtype=np.float64)
    for k in range(1, max_chunks + 1):
        sim.run(t_end=sim.state.t + chunk)
        cur = np.asarray(watch(sim), dtype=np.float64)
        speed = max(float(np.abs(sim.state.v).max()),
                    float(np.abs(sim.state.w).max()) * length)
        if np.max(np.abs(cur - prev)) < tol and speed * chunk < tol:
            return True, k
        prev = cur
    return False, max_chunks


def _cantilever_omega1(E: float, rho: float, D: float, L: float) -> float:
    return 2.0 * math.pi * vr.cantilever_first_frequency(E, rho, D, L)


def _mode1_shape(X: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Clamped–free first mode w(X) normalised to w(L) = 1 and its slope."""
    b = vr.CANTILEVER_BETA1 / L
    bl = vr.CANTILEVER_BETA1
    sg = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    bx = b * X
    w = np.cosh(bx) - np.cos(bx) - sg * (np.sinh(bx) - np.sin(bx))
    dw = b * (np.sinh(bx) + np.sin(bx) - sg * (np.cosh(bx) - np.cos(bx)))
    wl = math.cosh(bl) - math.cos(bl) - sg * (math.sinh(bl) - math.sin(bl))
    return w / wl, dw / wl


def _condensed_rotations(X: np.ndarray, w: np.ndarray, EI: float, kGA: float) -> np.ndarray:
    """Nodal rotations (θ_0 = 0, clamped) that minimise the one-point Timoshenko
    elements' bending + shear energy for the nodal deflections ``w``: the shape then
    carries no energy in the stiff shear–rotation modes (a clean low-mode start)."""
    Le = np.diff(X)
    s = np.diff(w) / Le
    n = X.size
    K = np.zeros((n, n))
    b = np.zeros(n)
    for e in range(n - 1):
        kb = EI / Le[e]
        ks = kGA * Le[e]
        # bending: kb/2 (θb − θa)²; shear: ks/2 (s − (θa + θb)/2)²
        idx = (e, e + 1)
        kb_m = kb * np.array([[1.0, -1.0], [-1.0, 1.0]]) + 0.25 * ks * np.ones((2, 2))
        for i in range(2):
            b[idx[i]] += 0.5 * ks * s[e]
            for j in range(2):
                K[idx[i], idx[j]] += kb_m[i, j]
    th = np.zeros(n)
    th[1:] = np.linalg.solve(K[1:, 1:], b[1:])
    return th


# ---------------------------------------------------------------------------- 1. axial waves
def case_axial_wave_speed(quick: bool = False) -> CaseResult:
    """Fixed–free bar released from its first axial mode shape u = u0 sin(πX/2L):
    the measured period T gives c = 4L/T (lumped-mass chain: exact
    (2c/L0) sin(π/4n), i.e. −0.03 % for n = 20)."""
    L, D, n = 100.0, 1.0, 20
    mat = pan_elastic()
    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    c_ref = vr.bar_wave_speed(E_PAN, RHO_PAN)
    probe = Probe(lambda s: s.state.x[tip, 0] - L)
    sim = Simulation(model, CentralDifference(), constraints=[Fixed([0], name="root")],
                     failure=False, outputs=[probe], history_every=1000)
    X = model.x0[:, 0].copy()
    sim.state.x[:, 0] += 1e-3 * L * np.sin(0.5 * math.pi * X / L)
    sim.run(t_end=(3 if quick else 6) * 4.0 * L / c_ref)
    T, nper = _period(*probe.arrays())
    c = 4.0 * L / T
    return result("axial_wave_speed", c_ref, c, TOLERANCES["axial_wave_speed"],
                   f"fixed-free bar L={L:g} µm, {n} elements, period over {nper} cycles; "
                   f"c in µm/µs", T_us=T, unit="m/s")


def case_axial_wave_front(quick: bool = False) -> CaseResult:
    """Velocity step V at the end of a long free bar; the front (where the axial
    velocity first reaches V/2) is timed at two stations: c = Δx / Δt."""
    L, D, n = 200.0, 1.0, 200
    mat = pan_elastic()
    model = straight_fibre(L, D, n, mat)
    s1, s2 = 50, 150
    V = 1.0
    c_ref = vr.bar_wave_speed(E_PAN, RHO_PAN)
    arrival = {s1: math.nan, s2: math.nan}
    # node 0 pulled away (−x) at V: a tension front runs along +x
    sim = Simulation(model, CentralDifference(),
                     constraints=[NodalMotion([0], dofs="x", velocity=-V, name="hammer")],
                     failure=False, history_every=1000)
    t_prev = 0.0
    v_prev = {s1: 0.0, s2: 0.0}
    t_stop = 1.3 * (s2 * L / n) / c_ref
    while sim.state.t < t_stop and math.isnan(arrival[s2]):
        sim.step()
        for s in (s1, s2):
            vs = -sim.state.v[s, 0]  # velocity at the half step t - dt/2
            if math.isnan(arrival[s]) and vs >= 0.5 * V:
                th = sim.state.t - 0.5 * sim.dt
                arrival[s] = t_prev + (th - t_prev) * (0.5 * V - v_prev[s]) / (vs - v_prev[s])
            v_prev[s] = vs
        t_prev = sim.state.t - 0.5 * sim.dt
    dx = (model.x0[s2, 0] - model.x0[s1, 0])
    c = dx / (arrival[s2] - arrival[s1])
    return result("axial_wave_front", c_ref, c, TOLERANCES["axial_wave_front"],
                   f"free bar L={L:g} µm, {n} elements, velocity step at one end, front "
                   f"(v = V/2) timed at X = {model.x0[s1, 0]:g} and {model.x0[s2, 0]:g} µm",
                   unit="m/s")


# ---------------------------------------------------------------------------- 2./7. vibration
def _free_vibration(quick: bool) -> dict:
    """Cantilever L/D = 50 released at rest from its first mode shape (tip amplitude
    1e-3 L; nodal rotations condensed, see :func:`_condensed_rotations`), 10 periods."""
    L, D = 50.0, 1.0
    n = 10 if quick else 20
    mat = pan_elastic()
    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    f_ref = vr.cantilever_first_frequency(E_PAN, RHO_PAN, D, L)
    probe = Probe(lambda s: s.state.x[tip, 1], every=2)
    energies = Probe(lambda s: (s.state.energy["kinetic"], s.state.energy["strain"]))
    sim = Simulation(model, CentralDifference(), constraints=[Fixed([0], name="root")],
                     failure=False, outputs=[probe, energies], history_every=50)
    X = model.x0[:, 0].copy()
    amp = 1e-3 * L
    w, _ = _mode1_shape(X, L)
    _, I, _ = _section_props(D)
    kGA = float(sim.beams.shear_k[0]) * mat.shear_modulus * math.pi * D * D / 4.0
    sim.state.x[:, 1] = amp * w
    sim.state.R[:] = _rot((0, 0, 1), _condensed_rotations(X, amp * w, E_PAN * I, kGA))
    n_periods = 10
    t0 = time.perf_counter()
    sim.run(t_end=n_periods / f_ref)
    h = sim.histories()
    e0 = h["strain"][0] + h["kinetic"][0]
    # After step n the state holds KE_n (¼m(v_{n−½}² + v_{n+½}²)) but U(x_{n+1}): pair
    # each KE_n with the strain energy recorded one step earlier, U(x_n).
    ek = np.asarray(energies.v)
    e_sync = ek[1:, 0] + ek[:-1, 1]
    return {"f_ref": f_ref, "probe": probe, "h": h, "e0": e0, "n": n, "L": L, "e_sync": e_sync,
            "wall": time.perf_counter() - t0, "steps": sim.state.step}


def case_cantilever_frequency(quick: bool = False) -> CaseResult:
    """First bending frequency of a cantilever (L/D = 50) from the zero crossings of
    its tip deflection in free vibration, vs Euler–Bernoulli."""
    r = cached(("vib", quick), lambda: _free_vibration(quick))
    t, y = r["probe"].arrays()
    T, nper = _period(t, y)
    return result("cantilever_frequency", r["f_ref"], 1.0 / T,
                   TOLERANCES["cantilever_frequency"],
                   f"cantilever L/D=50, {r['n']} elements, released from mode 1, period over "
                   f"{nper} cycles; MHz; rotary_scale auto", unit="MHz")


def case_energy_balance(quick: bool = False) -> CaseResult:
    """The solver's own energy-balance error over 10 periods of free vibration."""
    r = cached(("vib", quick), lambda: _free_vibration(quick))
    err = float(np.max(r["h"]["energy_error"]))
    return result("energy_balance", 0.0, err, TOLERANCES["energy_balance"],
                   "max of histories()['energy_error'] over 10 periods of free vibration",
                   rel_error=err, unit="1")


def case_energy_conservation(quick: bool = False) -> CaseResult:
    """KE + U constancy with both taken at the same instant t_n (every step)."""
    r = cached(("vib", quick), lambda: _free_vibration(quick))
    h = r["h"]
    err = float(np.max(np.abs(r["e_sync"] - r["e0"])) / r["e0"])
    lag = float(np.max(np.abs(h["kinetic"] + h["strain"] - r["e0"])) / r["e0"])
    return result("energy_conservation", 0.0, err, TOLERANCES["energy_conservation"],
                   "max |KE_n + U(x_n) − E0| / E0 over 10 periods, every step (the state's "
                   f"own KE + U pairs KE_n with U(x_n+1): {lag:.1e})", rel_error=err,
                   lagged=lag, unit="1")


# ---------------------------------------------------------------------------- 3. elastica
def _static_cantilever(L: float, D: float, n: int, loads_fn, ramp_periods: float,
                       tol: float, material: ElastoPlastic | None = None,
                       integrator: CentralDifference | None = None,
                       ) -> tuple[Simulation, dict]:
    """Cantilever (clamped at X = 0) under loads ``loads_fn(tip, history)`` ramped
    smoothly over ``ramp_periods`` first-mode periods with mass-proportional damping
    α = 2ω1 (critical for mode 1; it does not change the static solution) or the
    given ``integrator``, then settled until the tip moves less than ``tol`` µm per
    half period and no node faster than ``tol`` per half period (see :func:`_settle`)."""
    mat = material or pan_elastic()
    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    w1 = _cantilever_omega1(mat.youngs_modulus, mat.density, D, L)
    T1 = 2.0 * math.pi / w1
    Tr = ramp_periods * T1
    hist = lambda t: _smoothstep(t / Tr)  # noqa: E731
    loads = loads_fn(tip, hist)
    sim = Simulation(model, integrator or CentralDifference(damping=2.0 * w1),
                     constraints=[Fixed([0], name="root")], loads=loads, failure=False,
                     history_every=500)
    sim.run(t_end=Tr)

    ok, k = _settle(sim, lambda s: s.state.x[tip], 0.5 * T1, tol, 40, length=L)
    return sim, {"converged": ok, "chunks": k, "tip": tip, "T1": T1}


def _case_elastica(lam: float, quick: bool, name: str | None = None,
                   integrator: CentralDifference | None = None) -> CaseResult:
    L, D = 50.0, 1.0
    n = 12 if quick else 20
    A, I, _ = _section_props(D)
    EI = E_PAN * I
    P = lam * EI / L**2
    u_ref, w_ref = vr.elastica_cantilever_tip(lam)
    sim, info = _static_cantilever(
        L, D, n, lambda tip, h: [PointLoad([tip], "y", P, history=h, name="P")],
        ramp_periods=2.0, tol=1e-6 * L, integrator=integrator)
    x = sim.state.x[info["tip"]]
    u = (L - x[0]) / L
    w = x[1] / L
    eu = abs(u - u_ref) / u_ref
    ew = abs(w - w_ref) / w_ref
    if eu >= ew:
        comp, ref, which = u, u_ref, "u/L"
    else:
        comp, ref, which = w, w_ref, "w/L"
    note = (f"PL²/EI={lam:g}, L/D=50, {n} elements; u/L={u:.5f} (ref {u_ref:.5f}, "
            f"err {eu:.2%}), w/L={w:.5f} (ref {w_ref:.5f}, err {ew:.2%}); row shows {which}")
    if not info["converged"]:
        note += "; NOT settled"
    name = name or f"elastica_{lam:g}"
    res = result(name, ref, comp, TOLERANCES[name], note,
                  rel_error=max(eu, ew), u=u, w=w, u_ref=u_ref, w_ref=w_ref, err_u=eu,
                  err_w=ew, unit="1")
    res.passed = res.passed and info["converged"]
    return res


def case_elastica_1(quick: bool = False) -> CaseResult:
    """Large-deflection cantilever under a dead tip load PL²/EI = 1 vs the elastica."""
    return _case_elastica(1.0, quick)


def case_elastica_3(quick: bool = False) -> CaseResult:
    """Large-deflection cantilever under a dead tip load PL²/EI = 3 vs the elastica."""
    return _case_elastica(3.0, quick)


def case_elastica_10(quick: bool = False) -> CaseResult:
    """Large-deflection cantilever under a dead tip load PL²/EI = 10 vs the elastica."""
    return _case_elastica(10.0, quick)


def case_elastica_deposition_damping(quick: bool = False) -> CaseResult:
    """The elastica at PL²/EI = 3 settled with the deposition's damping as the pipeline
    sets it, mass-proportional α and local damping λ at the deposition's safety. The
    damping that ends every deposition stage (``DepositionConfig().integrator()``) must
    leave the static solution where it is."""
    from ..procedures.deposit import DepositionConfig

    return _case_elastica(3.0, quick, "elastica_deposition_damping",
                          DepositionConfig().integrator())


# ---------------------------------------------------------------------------- 4. roll-up
def case_circle_rollup(quick: bool = False) -> CaseResult:
    """End moment 2πEI/L (about the fixed z axis, ramped, damped to rest) rolls the
    cantilever into a full circle: the tip returns to the root."""
    L, D = 50.0, 1.0
    n = 16 if quick else 24
    _, I, _ = _section_props(D)
    M = vr.circle_rollup_moment(E_PAN * I, L)
    sim, info = _static_cantilever(
        L, D, n, lambda tip, h: [PointLoad([tip], "rz", M, history=h, name="M")],
        ramp_periods=3.0, tol=1e-6 * L)
    tip = info["tip"]
    gap = float(np.linalg.norm(sim.state.x[tip] - sim.state.x[0])) / L
    Rt = sim.state.R[tip]
    ang = math.atan2(Rt[1, 0], Rt[0, 0]) % (2 * math.pi)
    ang = min(ang, 2 * math.pi - ang)
    note = (f"L/D=50, {n} elements; |x_tip − x_root| / L; tip triad "
            f"{ang:.2e} rad from the root's (full turn)")
    if not info["converged"]:
        note += "; NOT settled"
    res = result("circle_rollup", 0.0, gap, TOLERANCES["circle_rollup"], note, rel_error=gap,
                 unit="1")
    res.passed = res.passed and info["converged"]
    return res


# ---------------------------------------------------------------------------- 8. objectivity
def _bent_state(quick: bool) -> dict:
    """A 3D-bent, twisted, stretched cantilever at rest (elastic)."""
    L, D, n = 20.0, 1.0, 8
    A, I, Jp = _section_props(D)
    EI = E_PAN * I
    P = 1.5 * EI / L**2

    def loads(tip, h):
        return [PointLoad([tip], "y", P, history=h, name="Py"),
                PointLoad([tip], "z", -0.7 * P, history=h, name="Pz"),
                PointLoad([tip], "x", 50.0 * P, history=h, name="Px"),
                PointLoad([tip], "rx", 0.5 * P * L, history=h, name="T")]

    sim, info = _static_cantilever(L, D, n, loads, ramp_periods=1.0, tol=1e-7 * L)
    return {"sim": sim, "L": L}


def case_objectivity_static(quick: bool = False) -> CaseResult:
    """Forces of the bent state, and of the same state rigidly rotated by a large Q
    about an arbitrary point (x' = p + Q(x − p), R' = Q R): f' must equal Q f."""
    b = cached(("bent", quick), lambda: _bent_state(quick))
    sim = b["sim"]
    beams = sim.beams
    x, R = sim.state.x.copy(), sim.state.R.copy()
    f0 = np.zeros((x.shape[0], 6))
    beams.compute(x, R, {k: v.copy() for k, v in sim.state.es.items()}, f0)
    worst = 0.0
    rng = np.random.default_rng(1234)
    for angle in (0.3, 2.0, math.pi - 1e-3, 3.0 * math.pi / 2.0):
        axis = rng.normal(size=3)
        Q = _rot(axis, angle)
        p = rng.normal(size=3) * 10.0
        x2 = p + (x - p) @ Q.T
        R2 = np.einsum("ij,njk->nik", Q, R)
        f2 = np.zeros_like(f0)
        beams.compute(x2, R2, {k: v.copy() for k, v in sim.state.es.items()}, f2)
        fr = np.concatenate([f0[:, :3] @ Q.T, f0[:, 3:] @ Q.T], axis=1)
        err_f = np.abs(f2[:, :3] - fr[:, :3]).max() / np.abs(f0[:, :3]).max()
        err_m = np.abs(f2[:, 3:] - fr[:, 3:]).max() / np.abs(f0[:, 3:]).max()
        worst = max(worst, err_f, err_m)
    return result("objectivity_static", 0.0, worst, TOLERANCES["objectivity_static"],
                   "max |f(Qx, QR) − Q f(x, R)| / max|f|, forces and moments separately, "
                   "4 rotations up to 3π/2", rel_error=worst, unit="1")


def case_objectivity_spin(quick: bool = False) -> CaseResult:
    """The bent state is spun rigidly (every DOF prescribed: node positions follow
    p + Q(t)(x − p) exactly through displacement histories, rotations ω n) by
    3 rad; the strain energy must not change."""
    b = cached(("bent", quick), lambda: _bent_state(quick))
    s0 = b["sim"]
    model = s0.model  # same (straight) reference geometry; the bent state is set below
    x0, R0 = s0.state.x.copy(), s0.state.R.copy()
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    p = np.array([3.0, -2.0, 1.0])
    total = 3.0
    n_steps = 600 if quick else 1500
    sim_probe = Simulation(model, CentralDifference(), failure=False)
    dt = sim_probe.dt
    omega = total / (n_steps * dt)
    cons = []
    for i in range(model.n_nodes):
        for k in range(3):
            def u(t, i=i, k=k):
                return float((p + _rot(axis, omega * t) @ (x0[i] - p))[k] - x0[i, k])
            cons.append(NodalMotion([i], dofs=k, displacement=u, name=f"n{i}_{k}"))
    for k in range(3):
        cons.append(NodalMotion(np.arange(model.n_nodes), dofs=3 + k,
                                velocity=float(omega * axis[k]), name=f"w{k}"))
    sim = Simulation(model, CentralDifference(dt=dt), constraints=cons, failure=False,
                     history_every=50)
    sim.state.x[:] = x0
    sim.state.R[:] = R0
    sim.run(n_steps=n_steps)
    h = sim.histories()
    U = h["strain"]
    drift = float(np.max(np.abs(U - U[0])) / U[0])
    Q = _rot(axis, omega * sim.state.t)
    pos_err = float(np.abs(sim.state.x - (p + (x0 - p) @ Q.T)).max() / b["L"])
    return result("objectivity_spin", 0.0, drift, TOLERANCES["objectivity_spin"],
                   f"max |U(t) − U0| / U0 over a prescribed rigid spin of {total:g} rad in "
                   f"{n_steps} steps (position error {pos_err:.1e} L)", rel_error=drift, unit="1")


# ---------------------------------------------------------------------------- extras
def case_torsion(quick: bool = False) -> CaseResult:
    """End torque T on a cantilever (about its axis, ramped, damped): φ = TL/(GJ)."""
    L, D, n = 20.0, 1.0, 5
    mat = pan_elastic()
    _, _, Jp = _section_props(D)
    GJ = mat.shear_modulus * Jp
    phi_ref = 1.0  # rad
    T = phi_ref * GJ / L
    model = straight_fibre(L, D, n, mat)
    tip = model.n_nodes - 1
    sim0 = Simulation(model, CentralDifference(), failure=False)
    # first torsional mode with the (scaled) rotary inertia of the solver
    Jtot = float(sim0.J.sum())
    w_t = (0.5 * math.pi) * math.sqrt(GJ / L / Jtot)
    Tt = 2 * math.pi / w_t
    hist = lambda t: _smoothstep(t / (2.0 * Tt))  # noqa: E731
    sim = Simulation(model, CentralDifference(damping=2.0 * w_t),
                     constraints=[Fixed([0], name="root")],
                     loads=[PointLoad([tip], "rx", T, history=hist, name="T")],
                     failure=False, history_every=500)
    sim.run(t_end=2.0 * Tt)
    ok, _ = _settle(sim, lambda s: s.state.R[tip].ravel(), 0.5 * Tt, 1e-9, 40)
    Rt = sim.state.R[tip]
    phi = math.atan2(Rt[2, 1], Rt[1, 1])
    res = result("torsion", phi_ref, phi, TOLERANCES["torsion"],
                  f"{n} elements, GJ = {GJ:.4g} mN·µm², twist 1 rad (rad)"
                  + ("" if ok else "; NOT settled"), unit="rad")
    res.passed = res.passed and ok
    return res


def case_axial_patch(quick: bool = False) -> CaseResult:
    """Irregular mesh under an end force F: every element strain is F/(EA)."""
    L, D = 20.0, 1.0
    rng = np.random.default_rng(7)
    cuts = np.sort(rng.uniform(0.0, L, 6))
    X = np.concatenate([[0.0], cuts, [L]])
    mat = pan_elastic()
    model = straight_fibre(L, D, 0, mat, spacing=X)
    A, _, _ = _section_props(D)
    eps_ref = 1e-3
    F = eps_ref * E_PAN * A
    tip = model.n_nodes - 1
    c = vr.bar_wave_speed(E_PAN, RHO_PAN)
    Ta = 4.0 * L / c
    sim = Simulation(model, CentralDifference(damping=0.5 * math.pi / Ta * 2.0),
                     constraints=[Fixed([0], name="root")],
                     loads=[PointLoad([tip], "x", F, history=lambda t: _smoothstep(t / (3 * Ta)))],
                     failure=False, history_every=1000)
    sim.run(t_end=3 * Ta)
    _settle(sim, lambda s: s.state.x[:, 0], Ta, 1e-9 * L, 200)
    eps = sim.element_fields()["axial_strain"]
    err = float(np.max(np.abs(eps - eps_ref)) / eps_ref)
    worst = float(eps[np.argmax(np.abs(eps - eps_ref))])
    return result("axial_patch", eps_ref, worst, TOLERANCES["axial_patch"],
                   f"{model.n_elements} elements, lengths {np.diff(X).min():.2f}..."
                   f"{np.diff(X).max():.2f} µm; worst element strain", rel_error=err, unit="1")
