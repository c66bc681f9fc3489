"""Invariants of the discrete model: objectivity, momentum and energy conservation.

Initial velocities: :class:`~fibredyn.solver.Simulation` has no initial-velocity
argument; the tests write ``sim.state.v``/``sim.state.w`` before the first step and
(:func:`set_initial_velocity`) also the initial kinetic energy, which ``_start``
otherwise leaves at 0 (see ``test_initial_velocity_enters_energy_reference``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from fibredyn._integrator_kernels import half_kinetic_energy
from fibredyn.bc import NodalMotion, RigidBody
from fibredyn.materials import ElastoPlastic
from fibredyn.model import Model
from fibredyn.rotations import rotvec_to_matrix
from fibredyn.solver import CentralDifference, Simulation
from fibredyn.verify import single_thread

E = 20.77
NU = 0.3


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def rot(rv):
    out = np.empty((3, 3))
    rotvec_to_matrix(float(rv[0]), float(rv[1]), float(rv[2]), out)
    return out


def fibre_model(points, material=None, diameter=1.0):
    m = Model()
    m.add_fibre(np.asarray(points, dtype=float), diameter,
                material or ElastoPlastic.elastic(E, poisson=NU))
    return m


def curved_points(rng, n_el=4, seg=2.0):
    d = rng.normal(size=(n_el, 3)) * 0.4 + np.array([1.0, 0.2, 0.0])
    d /= np.linalg.norm(d, axis=1)[:, None]
    return np.vstack([[0.0, 0.0, 0.0], np.cumsum(seg * d, axis=0)])


def stressed_state(rng, x0, spin=0.4, strain=0.03):
    """A bent, twisted, stretched configuration (not in equilibrium: stressed)."""
    n = x0.shape[0]
    Q = Rotation.random(random_state=rng).as_matrix()
    x = x0 @ Q.T + strain * rng.normal(size=x0.shape)
    R = np.stack([rot(rng.uniform(-spin, spin, 3)) @ Q for _ in range(n)])
    return x, R


def set_initial_velocity(sim, v, w):
    """Initial velocities (at t = −dt/2) and the matching initial kinetic energy."""
    sim.state.v[:] = v
    sim.state.w[:] = w
    sim.state.energy["kinetic"] = half_kinetic_energy(sim.state.v, sim.state.w, sim.m, sim.J)


class Recorder:
    """Simulation output: a function of the simulation after every step."""

    def __init__(self, fn):
        self.fn = fn
        self.v = []

    def maybe_record(self, sim, force=False):
        self.v.append(self.fn(sim))


# ------------------------------------------------------------------ objectivity (case 8)
@settings(max_examples=25, deadline=None)
@given(rv=st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3),
       p=st.lists(st.floats(-20.0, 20.0), min_size=3, max_size=3),
       seed=st.integers(0, 10_000))
def test_rigid_rotation_rotates_internal_forces(rv, p, seed):
    """f(p + Q(x − p), Q R) = Q f(x, R) for an elastic and a plastic (yielding) state."""
    rng = np.random.default_rng(seed)
    x0 = curved_points(rng)
    Q = rot(rv)
    p = np.asarray(p)
    for mat in (ElastoPlastic.elastic(E, poisson=NU),
                ElastoPlastic.bilinear(E, 0.46307, 0.1853, poisson=NU)):
        sim = Simulation(fibre_model(x0, mat), CentralDifference(), failure=False)
        bf = sim.beams
        x, R = stressed_state(rng, x0)
        es1, es2 = bf.init_state(), bf.init_state()
        f1 = np.zeros((x.shape[0], 6))
        f2 = np.zeros_like(f1)
        U1, W1, _ = bf.compute(x, R, es1, f1)
        x2 = np.ascontiguousarray(p + (x - p) @ Q.T)
        R2 = np.ascontiguousarray(np.einsum("ij,njk->nik", Q, R))
        U2, W2, _ = bf.compute(x2, R2, es2, f2)
        sf, sm = np.abs(f1[:, :3]).max(), np.abs(f1[:, 3:]).max()
        np.testing.assert_allclose(f2[:, :3], f1[:, :3] @ Q.T, rtol=0, atol=1e-10 * sf)
        np.testing.assert_allclose(f2[:, 3:], f1[:, 3:] @ Q.T, rtol=0, atol=1e-10 * sm)
        assert U2 == pytest.approx(U1, rel=1e-10)
        assert W2 == pytest.approx(W1, rel=1e-9, abs=1e-14 * abs(U1))
        np.testing.assert_allclose(es2["eps_p"], es1["eps_p"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(es2["el_out"], es1["el_out"], rtol=1e-9, atol=1e-12 * sf)


def _spin_constraints(x0, axis, p, omega):
    """Every DOF prescribed: node positions p + Q(t)(x0 − p) through exact
    displacement histories, nodal rotations at the constant spin ω·axis."""
    cons = []
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])

    def Q(t):
        th = omega * t
        return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)

    for i in range(x0.shape[0]):
        for k in range(3):
            cons.append(NodalMotion(
                [i], dofs=k, name=f"n{i}{k}",
                displacement=lambda t, i=i, k=k: float((p + Q(t) @ (x0[i] - p))[k] - x0[i, k])))
    for k in range(3):
        cons.append(NodalMotion(np.arange(x0.shape[0]), dofs=3 + k, name=f"w{k}",
                                velocity=float(omega * axis[k])))
    return cons, Q


def test_prescribed_rigid_spin_keeps_strain_energy():
    rng = np.random.default_rng(7)
    x_ref = curved_points(rng)
    model = fibre_model(x_ref)
    x, R = stressed_state(rng, x_ref)
    dt = Simulation(model, CentralDifference(), failure=False).dt
    axis = np.array([0.2, 0.9, -0.4])
    axis /= np.linalg.norm(axis)
    p = np.array([1.0, -3.0, 2.0])
    n_steps = 800
    omega = 4.0 / (n_steps * dt)  # 4 rad in total
    cons, Q = _spin_constraints(x, axis, p, omega)
    rec = Recorder(lambda s: s.state.energy["strain"])
    sim = Simulation(model, CentralDifference(dt=dt), constraints=cons, failure=False,
                     outputs=[rec])
    sim.state.x[:] = x
    sim.state.R[:] = R
    sim.run(n_steps=n_steps)
    U = np.asarray(rec.v)
    assert U[0] > 0
    assert np.abs(U - U[0]).max() / U[0] < 1e-10
    np.testing.assert_allclose(sim.state.x, p + (x - p) @ Q(sim.state.t).T, atol=1e-12)
    np.testing.assert_allclose(sim.state.R, np.einsum("ij,njk->nik", Q(sim.state.t), R),
                               atol=1e-12)


def test_rigid_body_spin_keeps_strain_energy():
    rng = np.random.default_rng(7)
    x_ref = curved_points(rng)
    model = fibre_model(x_ref)
    x, R = stressed_state(rng, x_ref)
    dt = Simulation(model, CentralDifference(), failure=False).dt
    n_steps = 800
    omega = 4.0 / (n_steps * dt)
    body = RigidBody(np.arange(model.n_nodes), {"x": 0.0, "y": 0.0, "z": 0.0, "rx": 0.0,
                                                "ry": 0.0, "rz": omega}, name="spin")
    rec = Recorder(lambda s: s.state.energy["strain"])
    sim = Simulation(model, CentralDifference(dt=dt), constraints=[body], failure=False,
                     outputs=[rec])
    sim.state.x[:] = x
    sim.state.R[:] = R
    sim.run(n_steps=n_steps)
    U = np.asarray(rec.v)
    assert np.abs(U - U[0]).max() / U[0] < 1e-6


# ------------------------------------------------------------------ momentum
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_free_beam_conserves_linear_and_angular_momentum(seed):
    """No BCs: P = Σ m v and L = Σ (x × m v + J ω) (x at n+1, v and ω at n+½: the
    leapfrog-conserved pair) stay constant to round-off while the beam flies,
    spins and vibrates (large rotations)."""
    rng = np.random.default_rng(seed)
    x0 = curved_points(rng, n_el=5)
    model = fibre_model(x0)
    sim = Simulation(model, CentralDifference(), failure=False, history_every=1000)
    n = model.n_nodes
    W = rng.normal(size=3) * 0.3  # rad/µs: a rigid spin (large rotation over the run) ...
    c = x0.mean(axis=0)
    v = rng.normal(size=3) * 0.1 + np.cross(W, x0 - c) + rng.normal(size=(n, 3)) * 0.05
    w = W + rng.normal(size=(n, 3)) * 0.005  # ... plus deformation
    set_initial_velocity(sim, v, w)

    def momenta(s):
        m, J = s.m[:, None], s.J[:, None]
        P = (m * s.state.v).sum(axis=0)
        L = (m * np.cross(s.state.x, s.state.v)).sum(axis=0) + (J * s.state.w).sum(axis=0)
        return np.concatenate([P, L])

    rec = Recorder(momenta)
    sim.outputs.append(rec)
    sim.run(n_steps=4000)
    hist = np.asarray(rec.v)
    P, L = hist[:, :3], hist[:, 3:]
    assert sim.state.energy["strain"] > 0  # it did deform
    total_angle = np.linalg.norm(W) * sim.state.t
    assert total_angle > 0.3
    p_scale = (sim.m * np.linalg.norm(v, axis=1)).sum()
    l_scale = (sim.m * np.linalg.norm(x0 - 0, axis=1) * np.linalg.norm(v, axis=1)).sum()
    assert np.abs(P - P[0]).max() < 1e-12 * p_scale
    assert np.abs(L - L[0]).max() < 1e-11 * l_scale


# ------------------------------------------------------------------ energy
def _random_velocity_run(vel, rot_vel, safety, n_steps=3000):
    model = Model()
    model.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                    ElastoPlastic.elastic(E, poisson=NU), element_length=10.0 / 3)
    sim = Simulation(model, CentralDifference(safety=safety), failure=False, history_every=10)
    set_initial_velocity(sim, vel, rot_vel)
    e0 = float(sim.state.energy["kinetic"])
    rec = Recorder(lambda s: (s.state.energy["kinetic"], s.state.energy["strain"]))
    sim.outputs.append(rec)
    sim.run(n_steps=n_steps)
    ke, u = np.asarray(rec.v).T
    # after step n the state holds KE_n and U(x_{n+1}): pair KE_n with U(x_n)
    sync = np.abs(ke[1:] + u[:-1] - e0).max() / e0
    return sim, sync


velocities = st.lists(st.floats(-0.05, 0.05), min_size=12, max_size=12).filter(
    lambda a: np.linalg.norm(a) > 1e-3)
spins = st.lists(st.floats(-0.005, 0.005), min_size=12, max_size=12)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vel=velocities, rot_vel=spins)
def test_energy_conserved_random_velocities(vel, rot_vel):
    """Free 3-element beam, small random nodal velocities and spins (every mode
    excited, up to the highest): KE + U at the same instant is constant within 1e-2.
    safety = 0.05: the kinetic-energy measure ¼m(v⁻² + v⁺²) of a mode at ω·dt has an
    O((ω·dt)²) error, which at the default safety (ω_max·dt ≈ 1.8) is O(1)."""
    sim, sync = _random_velocity_run(np.reshape(vel, (4, 3)), np.reshape(rot_vel, (4, 3)),
                                     safety=0.05)
    assert sync < 1e-2


def test_energy_error_history_random_velocities():
    rng = np.random.default_rng(0)
    sim, sync = _random_velocity_run(rng.normal(size=(4, 3)) * 0.01,
                                     rng.normal(size=(4, 3)) * 0.001, safety=0.05)
    assert sync < 1e-2  # the synchronised balance holds ...
    assert sim.histories()["energy_error"].max() < 1e-2  # ... the solver's does not


def test_initial_velocity_enters_energy_reference():
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(E, poisson=NU), element_length=10.0 / 3)
    sim = Simulation(m, CentralDifference(), failure=False)
    sim.state.v[:, 1] = 0.01  # rigid translation: nothing deforms
    sim.run(n_steps=100)
    assert sim.energy_error() < 1e-6


# ------------------------------------------------------------------ kinetic damping
def _tip_load_run(integrator, n_periods):
    """Cantilever L/D = 50 (10 elements) under a suddenly applied dead tip load
    PL²/EI = 1, run for ``n_periods`` first-mode periods; (simulation, elastica tip)."""
    from fibredyn.bc import Fixed, PointLoad
    from fibredyn.verify import references as vr

    L, D, n = 50.0, 1.0, 10
    EI = E * math.pi * D**4 / 64
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0]]), D,
                ElastoPlastic.elastic(E, poisson=NU), element_length=L / n)
    T1 = 1.0 / vr.cantilever_first_frequency(E, 1.18e-6, D, L)
    sim = Simulation(m, integrator, constraints=[Fixed([0])],
                     loads=[PointLoad([n], "y", EI / L**2)], failure=False, history_every=20)
    sim.run(t_end=n_periods * T1)
    return sim, vr.elastica_cantilever_tip(1.0)


def _kinetic_damping_run(safety):
    """The tip-loaded cantilever settled by kinetic damping for 3 first-mode periods."""
    return _tip_load_run(CentralDifference(safety=safety, kinetic_damping=True), 3.0)


def test_kinetic_damping_is_dissipative_and_settles():
    sim, (u_ref, w_ref) = _kinetic_damping_run(safety=0.5)
    h = sim.histories()
    # dissipative: KE + U never above the work of the load (1e-3: the histories pair
    # KE_n with U(x_{n+1}), see test_energy_error_history_random_velocities)
    assert np.all(h["kinetic"] + h["strain"] <= h["external_work"] * (1 + 1e-3) + 1e-18)
    assert sim.state.energy["kinetic"] < 1e-12 * sim.state.energy["strain"]
    w = sim.state.x[-1, 1] / 50.0
    assert w == pytest.approx(w_ref, rel=5e-3)  # 10 elements: −0.18 % (1/(4n²))


def test_kinetic_damping_stable_at_default_safety():
    sim, (u_ref, w_ref) = _kinetic_damping_run(safety=0.9)
    assert sim.state.x[-1, 1] / 50.0 == pytest.approx(w_ref, rel=5e-3)


# ------------------------------------------------------------------ local damping
def test_local_damping_force_opposes_motion_with_a_share_of_the_unbalanced_force():
    from fibredyn._integrator_kernels import local_damping_force

    assert local_damping_force(2.0, 1.0, 0.5) == -1.0    # accelerating: force cut
    assert local_damping_force(-2.0, 1.0, 0.5) == -1.0   # decelerating: force raised
    assert local_damping_force(-2.0, -1.0, 0.5) == 1.0
    assert local_damping_force(2.0, 0.0, 0.5) == 0.0     # at rest: nothing
    assert local_damping_force(0.0, 3.0, 0.5) == 0.0     # steady motion: nothing


def _local_damping_run(local, damping=0.0, n_periods=3.0):
    return _tip_load_run(CentralDifference(damping=damping, local_damping=local), n_periods)


def test_local_damping_books_its_work_and_settles_to_the_static_solution():
    """A suddenly applied dead tip load PL²/EI = 1: with λ = 0.5 alone the cantilever
    comes to rest at the elastica within 6 first-mode periods, the energy balance
    (the local damping's work in damping_work) closes, and nothing is created."""
    sim, (u_ref, w_ref) = _local_damping_run(0.5, n_periods=6.0)
    h = sim.histories()
    # 2e-7: the pairing of KE_n with U(x_n+1) while it still moved (undamped: 3e-4)
    assert sim.energy_error() < 1e-6
    assert np.all(h["kinetic"] + h["strain"] <= h["external_work"] * (1 + 1e-3) + 1e-18)
    # at rest, what the load put in beyond the strain energy went into the damping
    e = sim.state.energy
    assert e["damping_work"] == pytest.approx(e["external_work"] - e["strain"], rel=1e-4)
    assert sim.state.energy["kinetic"] < 1e-6 * sim.state.energy["strain"]
    assert sim.state.x[-1, 1] / 50.0 == pytest.approx(w_ref, rel=5e-3)
    # without it the same run still rings with most of the load's surplus work
    und, _ = _local_damping_run(0.0, n_periods=6.0)
    assert und.state.energy["kinetic"] > 1e3 * sim.state.energy["kinetic"]


def test_local_damping_out_of_range_is_refused():
    with pytest.raises(ValueError, match="local_damping"):
        CentralDifference(local_damping=1.0)
    with pytest.raises(ValueError, match="local_damping"):
        CentralDifference(local_damping=-0.1)


# ------------------------------------------------------------------ held elements left out
@pytest.mark.parametrize("compiled", [True, False])
def test_skipping_held_elements_changes_nothing_that_moves(compiled):
    """A fibre held over its first half (all 6 DOFs of those nodes, held stretched by
    1 %, so that their elements store energy) and pulled sideways at the tip: leaving
    the held part's own elements out of the beam forces gives the free nodes the same
    motion bit for bit, in the compiled blocks and in Python steps; the strain energy
    lacks exactly the energy of the left-out elements; releasing the hold brings them
    back."""
    from fibredyn.bc import Fixed, PointLoad

    def run(skip):
        m = Model()
        m.add_fibre(np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]), 0.6,
                    ElastoPlastic.elastic(E, poisson=NU), element_length=2.0)
        held = np.arange(6)
        sim = Simulation(m, CentralDifference(damping=0.2),
                         constraints=[Fixed(held, name="asleep")],
                         loads=[PointLoad([m.n_nodes - 1], "z", 1e-3)], failure=False)
        sim.state.x[held, 0] *= 1.01
        if skip:
            assert sim.skip_held_elements("asleep") == 5
        if compiled:
            sim.run(n_steps=400)
        else:
            for _ in range(400):
                sim.step()
        return sim

    a, b = run(False), run(True)
    assert np.array_equal(a.state.x, b.state.x)
    assert np.array_equal(a.state.R, b.state.R)
    u_held = float(a.state.es["el_out"][:5, 3].sum())
    assert u_held > 1e-3 * a.state.energy["strain"] > 0.0
    assert np.all(b.state.es["el_out"][:5, 3] == 0.0)
    assert b.state.energy["strain"] == pytest.approx(a.state.energy["strain"] - u_held,
                                                     rel=1e-9)
    b.release("asleep")
    assert b.beams.skipped is None
    with pytest.raises(ValueError, match="failure"):
        m = a.model
        Simulation(m, CentralDifference(), constraints=[Fixed([0, 1], name="asleep")],
                   failure=True).skip_held_elements("asleep")


def test_arc_coordinates_are_the_running_lengths_of_each_fibre():
    """``Model.arc_coordinates``: per fibre, the running sum of the element lengths
    from 0, the same floats as ``np.cumsum`` of them (the broad phase's exclusion of
    near neighbours along a fibre compares them)."""
    from fibredyn.network.generate import generate_network

    net = generate_network(cell=(60.0, 60.0), n_fibres=7, element_length=1.7, seed=5)
    m = Model.from_network(net, [ElastoPlastic.pan_table1()])
    a0, a1 = m.arc_coordinates()
    L = m.lengths()
    for f in range(m.n_fibres):
        a, b = m.fibre_elems[f], m.fibre_elems[f + 1]
        assert a0[a] == 0.0
        assert np.array_equal(a1[a:b], np.cumsum(L[a:b]))
        assert np.array_equal(a0[a:b], a1[a:b] - L[a:b])
