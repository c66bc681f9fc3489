"""Physics tests of beam contact (issue 3): the verification cases of
:mod:`fibredyn.verify` (contact, friction, bonds) plus finer checks of the same runs.

Loads are 0.01 mN (a typical fibre–fibre contact force in the paper's networks),
fibres PAN, D = 0.6 µm, 1 µm elements unless stated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fibredyn import BeamContact, CentralDifference, Model, Simulation, verify
from fibredyn.verify import CaseResult, single_thread
from fibredyn.verify import bonds as vb
from fibredyn.verify import contact as vc
from fibredyn.verify import friction as vf
from fibredyn.verify import harness as vh
from fibredyn.verify import setups as su

ENDPOINT_BUG = (
    "contact/_forces.py beam_contact_forces: a closest point clamped to an element's "
    "START node (s = 0 or t = 0) is kept although the previous element of the fibre holds "
    "the true closest point in its interior, so near a node a crossing is counted twice "
    "(force and stiffness up to 2x) and the duplicate vanishes at the node (force jump)"
)
LINE_CONTACT_BUG = (
    "contact/_forces.py beam_contact_forces: every overlapping element pair of two "
    "parallel fibres carries the full penalty force k·p regardless of its overlap length, "
    "so the total force depends on where the element boundaries are (x2 between aligned "
    "and offset nodes)"
)


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    verify.clear_cache()
    with single_thread():
        yield
    verify.clear_cache()


def _ok(r: CaseResult) -> None:
    assert isinstance(r, CaseResult)
    assert r.passed, (f"{r.name}: reference {r.reference:.6g}, computed {r.computed:.6g}, "
                      f"rel. error {r.rel_error:.3g} > tol {r.tolerance:.3g} or check failed; "
                      f"{r.note}")


# ---------------------------------------------------------------------------- 1. press
def test_press_reaction_equals_load():
    r = vc.case_press_reaction(quick=True)
    _ok(r)
    assert r.details["ke"] < 1e-12, "not at rest"
    assert r.details["n_contacts"] == 1


def test_press_penetration_below_5pct_of_diameter():
    r = vc.case_press_penetration(quick=True)
    _ok(r)
    assert r.details["pen"] > 0.0


# ---------------------------------------------------------------------------- 2. friction
def test_dynamic_friction_plateau_is_fd_n():
    _ok(vf.case_friction_dynamic(quick=True))


def test_dynamic_friction_has_no_spikes_at_element_boundaries():
    r = vf.case_friction_dynamic(quick=True)
    assert r.details["max_interval_deviation"] < 0.03, r.note


def test_static_friction_peak_is_fs_n_at_small_dc_v():
    _ok(vf.case_friction_static(quick=True))


def test_friction_with_dc_zero_is_fs_n():
    """DC = 0: μ = FS at any speed; the sliding force is FS·N."""
    r = vf._slide_run(dc=0.0, v=0.2, slide=0.4)
    steady = r["ux"] > 0.1
    assert steady.sum() > 50
    f = r["fx"][steady].mean()
    assert f == pytest.approx(1.0 * su.LOAD, rel=0.03)


def test_friction_and_contact_energy_close_the_balance():
    r = vf.case_sliding_energy(quick=True)
    _ok(r)
    d = vh.CACHE[("slide_dyn", True)]
    # the friction dissipation is the work the pulling reaction put in (to 2 %)
    assert d["friction_work"] > 0
    assert d["friction_work"] == pytest.approx(-d["contact_work"], rel=0.02)


# ---------------------------------------------------------------------------- 3. collision
def test_frictionless_collision_conserves_energy():
    r = vc.case_collision_energy(quick=True)
    _ok(r)
    assert r.details["max_stored"] > 0.05 * r.details["e0"], "the fibres did not collide"


# ---------------------------------------------------------------------------- 4. self contact
def test_straight_and_tightly_bent_fibres_have_no_self_contact():
    _ok(vc.case_self_no_false())


def test_fold_geometry_gives_repulsive_self_contact():
    """A hairpin whose arms overlap by 0.02 µm: self contacts between the arms, pushing
    the upper arm up and the lower arm down."""
    m = Model()
    R = 0.5 * (su.D - 0.02)
    th = np.linspace(-0.5 * np.pi, -1.5 * np.pi, 60)
    pts = np.vstack([[[4.0, 0.0, 0.0]],
                     np.stack([R * np.cos(th), R + R * np.sin(th), 0 * th], 1),
                     [[4.0, 2 * R, 0.0]]])
    m.add_fibre(pts, su.D, su.pan_elastic(), element_length=0.2)
    f, c = su.contact_forces(m, BeamContact())
    con = c.contacts()
    assert con["fn"].size > 0
    assert np.all(con["fn"] > 0)
    upper = m.x0[:, 1] > R
    assert f[upper, 1].sum() > 0 and f[~upper, 1].sum() < 0
    assert np.all(np.isfinite(f))


def test_folded_fibre_self_contact_balances_pinch():
    _ok(vc.case_self_fold(quick=True))


# ---------------------------------------------------------------------------- 5. degenerate pairs
def test_parallel_sliding_keeps_normal_force():
    _ok(vc.case_parallel_sliding(quick=True))


def test_crossing_force_is_continuous_across_a_node():
    _ok(vc.case_crossing_continuity(quick=True))


def test_parallel_force_does_not_depend_on_node_alignment():
    _ok(vc.case_parallel_continuity(quick=True))


def test_end_to_end_push_reaction():
    _ok(vc.case_end_to_end(quick=True))


def _pair_forces(p, q, el_p=1.0, el_q=1.0):
    m = Model()
    m.add_fibre(np.asarray(p, float), su.D, su.pan_elastic(), element_length=el_p)
    m.add_fibre(np.asarray(q, float), su.D, su.pan_elastic(), element_length=el_q)
    f, c = su.contact_forces(m, BeamContact(mode="frictionless"))
    return f, c, m


@pytest.mark.parametrize("q", [
    [[1.5, 0.59, 0], [4.5, 0.59, 0]],                 # parallel, on top
    [[1.5, 0.59, 0], [4.5, 0.59 + 3e-7, 0]],           # nearly parallel (tilt 1e-7)
    [[4.5, 0.59, 0], [1.5, 0.59, 0]],                 # antiparallel
    [[3.0, 0.59, 0], [6.0, 0.59, 0]],                 # parallel, nodes aligned
    [[3.59, 0, 0], [6.59, 0, 0]],                     # collinear, end to end, 0.01 overlap
    [[3.0 + 0.6 - 1e-9, 0, 0], [6.0, 0, 0]],          # collinear, caps barely touching
    [[3.3, 0, 0], [6.3, 0, 0]],                       # collinear, half a radius in
    [[1.5, 0, 0], [2.5, 0, 0]],                       # coincident axes (inside A)
    [[2.0, 0.3, 0], [2.0, 0.3 + 1e-12, 1.0]],         # tiny segment-length scale offsets
])
def test_degenerate_pairs_give_finite_bounded_forces(q):
    f, c, m = _pair_forces([[0, 0, 0], [3, 0, 0]], q)
    assert np.all(np.isfinite(f))
    con = c.contacts()
    assert np.all(np.isfinite(con["gap"])) and np.all(np.isfinite(con["fn"]))
    # bounded by the penalty force at full overlap of every pair
    sim = Simulation(m, CentralDifference(), failure=False)
    kmax = su.penalty_stiffness(c, sim, 0, m.n_elements - 1)
    assert np.abs(f[:, :3]).sum() <= 2 * con["fn"].size * kmax * 2 * su.D + 1e-30
    # action = reaction
    assert np.allclose(f[:, :3].sum(axis=0), 0.0, atol=1e-12)


def test_end_to_end_force_grows_continuously_with_overlap():
    """Collinear fibres end to end: the axial force rises continuously from zero as
    the end caps overlap, along the common axis."""
    fx = []
    for o in np.linspace(0.0, 0.2, 41):
        f, c, m = _pair_forces([[0, 0, 0], [3, 0, 0]], [[3.6 - o, 0, 0], [6.6 - o, 0, 0]])
        b = su.fibre_nodes(m, 1)
        fx.append(f[b, 0].sum())
        assert abs(f[b, 1].sum()) < 1e-15 and abs(f[b, 2].sum()) < 1e-15
    fx = np.array(fx)
    assert fx[0] == 0.0 and np.all(np.diff(fx) > 0)
    slope = np.diff(fx)
    assert slope.max() / slope.min() < 1.01  # linear penalty, no jumps


def test_crossing_sweep_is_finite_and_repulsive():
    r = vc.crossing_sweep(21)
    assert np.all(np.isfinite(r)) and np.all(r[:, 2] > 0)


# ---------------------------------------------------------------------------- friction history
def test_stick_survives_contact_moving_to_neighbour_element():
    r = vf.case_stick_across_node(quick=True)
    _ok(r)
    assert r.details["elements"] == [3, 4]
    assert r.details["ft"] == pytest.approx(r.details["T"], rel=0.02)
    assert r.details["T"] < r.details["slip_limit"]


def test_stick_has_no_jolt_when_contact_changes_element():
    r = vf.case_stick_across_node(quick=True)
    assert r.details["ux_amplitude"] < 0.1 * r.details["u_el"], r.note


# ---------------------------------------------------------------------------- plane, erosion, bonds
def test_rigid_plane_reaction_equals_load():
    _ok(vc.case_rigid_plane(quick=True))


def test_eroded_element_leaves_contact():
    r = vc.case_erosion(quick=True)
    _ok(r)
    assert r.details["fn_before"] == pytest.approx(su.LOAD, rel=0.01)


def test_eroded_element_leaves_contact_in_reference_geometry():
    """Static: the same overlapping crossing with and without its element active."""
    m = su.crossed_pair(gap=-0.01)
    f, c = su.contact_forces(m, BeamContact())
    assert c.n_active == 1
    e = int(c.contacts()["i"][0])
    sim = Simulation(m, CentralDifference(), contact=[BeamContact()], failure=False)
    sim.state.es["active"][e] = False
    sim.state.f_con[:] = 0.0
    sim.contact[0].compute(sim)
    assert sim.contact[0].n_active == 0
    assert np.all(sim.state.f_con == 0.0)


def test_bonded_crosslink_carries_tension():
    r = vb.case_bonded_tension(quick=True)
    _ok(r)
    assert r.details["n_bonds"] >= 1
    # the fibres separated (tension), but only by the order of the penalty stretch
    assert 0.0 < r.details["stretch"] < 2.0 * r.details["penalty_stretch"] + 1e-3


def test_frictional_contact_does_not_carry_tension():
    """Control for the bonded test: the same pull-off in the frictional mode lets B
    leave (no reaction at the end)."""
    model = su.crossed_pair(gap=-0.001, length_b=3.0)
    a = su.fibre_nodes(model, 0)
    b = su.fibre_nodes(model, 1)
    from fibredyn import Fixed, PointLoad, RigidBody
    sim = Simulation(model, CentralDifference(), contact=[BeamContact()],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"x": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0,
                                                "rz": 0.0}, name="B")],
                     loads=[PointLoad(b, "y", su.LOAD / len(b))], failure=False,
                     history_every=100)
    sim.run(n_steps=2000)
    assert sim.contact[0].n_active == 0
    assert abs(sim.histories()["A.fy"][-1]) < 1e-12


# ---------------------------------------------------------------------------- suite plumbing
def test_case_list_is_consistent():
    assert len(set(verify.CONTACT_CASE_NAMES)) == len(verify.CONTACT_CASE_NAMES)
    with pytest.raises(KeyError):
        verify.run_case("no_such_case")
    r = verify.run_case("contact_self_no_false")
    assert r.passed and r.runtime_s >= 0 and math.isfinite(r.rel_error)


# ------------------------------------------------------------ the skin is performance only
def _sliding_crossings(skin, partial=True):
    """A fibre dragged fast (5 µm/µs) across two clamped fibres it presses on: contacts
    start, slide, change elements and end; the neighbour list is rebuilt often."""
    from fibredyn.bc import Fixed, NodalMotion, PointLoad
    from fibredyn.materials import pan_table1

    m = Model()
    mat = pan_table1()
    m.add_fibre(np.array([[0.0, 0.0, 5.0], [12.0, 0.0, 5.0]]), 0.6, mat, element_length=1.0)
    m.add_fibre(np.array([[0.0, 0.0, 8.0], [12.0, 0.0, 8.0]]), 0.6, mat, element_length=1.0)
    m.add_fibre(np.array([[2.0, 0.595, 0.0], [3.0, 0.595, 13.0]]), 0.6, mat,
                element_length=1.0)
    ends = [int(m.fibre_nodes[f]) for f in range(3)] + \
        [int(m.fibre_nodes[f + 1] - 1) for f in range(3)]
    cons = [Fixed([ends[0], ends[3], ends[1], ends[4]], name="clamp"),
            NodalMotion([ends[2], ends[5]], dofs=0, velocity=5.0, name="drag"),
            Fixed([ends[2], ends[5]], dofs=(1, 2), name="guide")]
    bc = BeamContact(skin=skin)
    dragged = np.arange(int(m.fibre_nodes[2]) + 1, int(m.fibre_nodes[3]) - 1)
    press = PointLoad(dragged, 1, -0.002, name="press")
    sim = Simulation(m, CentralDifference(damping=0.05), contact=[bc], constraints=cons,
                     loads=[press], failure=False)
    sim.run(n_steps=1)
    bc.nlist.partial_updates = partial
    n_contacts = []
    for _ in range(30):
        sim.run(n_steps=100)
        n_contacts.append(bc.n_active)
    return sim, bc, n_contacts


def test_skin_never_changes_the_contact_forces():
    """The skin (fixed small, fixed large, automatic) and partial list updates change
    which pairs are tested, not which are in contact: the same trajectories to
    round-off."""
    runs = {k: _sliding_crossings(k) for k in (0.05, None, 1.5)}
    runs["full rebuilds"] = _sliding_crossings(0.05, partial=False)
    ref, bc_ref, nc = runs[0.05]
    assert max(nc) >= 2 and ref.state.energy["friction_work"] > 0
    nl = bc_ref.nlist
    assert nl.n_partial > 20 and nl.n_builds < nl.n_partial  # fast motion: many updates
    full = runs["full rebuilds"][1].nlist
    assert full.n_partial == 0 and full.n_builds > 20
    for sim, bc, nc_k in runs.values():
        assert nc_k == nc
        assert bc.nlist.n_builds >= 1
        np.testing.assert_allclose(sim.state.x, ref.state.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sim.state.energy["friction_work"],
                                   ref.state.energy["friction_work"], rtol=1e-9)


def _stretched_mat(affine: bool):
    """The crossing mat of :func:`_small_mat` pulled apart in x like a tensile test (left
    ends of the x-fibres clamped, right ends at 3 µm/µs, the ends of the z-fibres carried
    along at the speed of their place, 3 µm/µs · x/14 µm) while the z-fibres are pressed
    onto the x-fibres: the whole mat stretches and the contacts slide."""
    from fibredyn.bc import Fixed, NodalMotion, PointLoad

    m = _small_mat()
    fn = m.fibre_nodes
    left = [int(fn[f]) for f in range(0, 16, 2)]
    right = [int(fn[f + 1] - 1) for f in range(0, 16, 2)]
    top = np.concatenate([np.arange(fn[f], fn[f + 1]) for f in range(1, 16, 2)])
    carry = [NodalMotion([int(fn[f]), int(fn[f + 1] - 1)], dofs=0,
                         velocity=3.0 * float(m.x0[fn[f], 0]) / 14.0, name=f"carry{f}")
             for f in range(1, 16, 2)]
    bc = BeamContact(skin=0.3)
    sim = Simulation(m, CentralDifference(damping=0.05), contact=[bc], failure=False,
                     constraints=[Fixed(left, name="clamp"),
                                  NodalMotion(right, dofs=0, velocity=3.0, name="pull"),
                                  *carry],
                     loads=[PointLoad(top, 1, -0.0005, name="press")])
    sim.run(n_steps=1)
    bc.nlist.affine = affine
    for _ in range(20):
        sim.run(n_steps=100)
    return sim, bc


def test_affine_list_never_changes_the_contact_forces():
    """Measuring displacements from the fitted affine motion (fewer list updates in a
    stretched mat) changes which pairs are tested, not the forces: the same
    trajectory to round-off."""
    (s1, b1), (s0, b0) = _stretched_mat(True), _stretched_mat(False)
    n1 = b1.nlist.n_builds + b1.nlist.n_partial
    n0 = b0.nlist.n_builds + b0.nlist.n_partial
    assert b0.n_active >= 8 and s0.state.energy["friction_work"] > 0
    assert n0 >= 50 and n1 < 0.75 * n0, (n1, n0)
    np.testing.assert_allclose(s1.state.x, s0.state.x, rtol=0, atol=1e-12)
    assert s1.state.energy["friction_work"] == pytest.approx(
        s0.state.energy["friction_work"], rel=1e-9)


def _small_mat():
    from fibredyn.materials import pan_table1

    m = Model()
    mat = pan_table1()
    for k in range(8):
        m.add_fibre(np.array([[0.0, 0.0, 1.0 + 1.5 * k], [14.0, 0.0, 1.3 + 1.5 * k]]), 0.6,
                    mat, element_length=1.0)
        m.add_fibre(np.array([[1.0 + 1.5 * k, 0.59, 0.0], [1.2 + 1.5 * k, 0.59, 14.0]]), 0.6,
                    mat, element_length=1.0)
    return m


@pytest.mark.parametrize("work", [0.0, 1e-4])
def test_contact_result_does_not_depend_on_thread_count(work):
    """Chunked parallel passes with sums in chunk order and a scatter by node ranges:
    the same bits on 1 and 2 threads (without and with adhesion, W in mN/µm)."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    out = []
    before = numba.get_num_threads()
    for th in (1, 2):
        numba.set_num_threads(th)
        try:
            bc = BeamContact(work_of_adhesion=work)
            from fibredyn.bc import Fixed, PointLoad

            m = _small_mat()
            fn = m.fibre_nodes
            bottom = np.concatenate([np.arange(fn[f], fn[f + 1]) for f in range(0, 16, 2)])
            top = np.concatenate([np.arange(fn[f], fn[f + 1]) for f in range(1, 16, 2)])
            sim = Simulation(m, CentralDifference(damping=0.1), contact=[bc], failure=False,
                             constraints=[Fixed(bottom)],
                             loads=[PointLoad(top, 1, -0.0005, name="press")])
            n_max = 0
            for _ in range(30):
                sim.run(n_steps=10)
                n_max = max(n_max, bc.n_active)
            out.append((sim.state.x.copy(), dict(sim.state.energy), n_max))
        finally:
            numba.set_num_threads(before)  # later tests in this process see their count
    (x1, e1, n1), (x2, e2, n2) = out
    assert n1 == n2 and n1 >= 32
    assert np.array_equal(x1, x2)
    assert e1 == e2


# ------------------------------------------------ capstan: sliding friction at the defaults
# (issue 12) the verification cases use the pipeline's contact defaults (no damping or
# tangential setting given); quick mode slides 0.4 µm in ~4500 steps of a 60-element fibre
@pytest.mark.parametrize("case", [vf.case_capstan_fibre_half_pi, vf.case_capstan_fibre_pi,
                                  vf.case_capstan_sphere, vf.case_capstan_paper_pi])
def test_capstan_law_in_steady_sliding_with_default_contact(case):
    r = case(quick=True)
    _ok(r)
    # the contact slides smoothly: the pulling force fluctuates by a few % at most
    assert r.details["ratio_sd"] < 0.05 * r.reference, r.note
    assert r.details["friction_work"] > 0


def test_capstan_at_a_short_time_step():
    """The paper-friction capstan with the time step halved by the drum's elements (its
    contacts 4 times as stiff) holds the capstan law as at the fibre's own step."""
    r = vf.case_capstan_paper_short_dt(quick=True)
    _ok(r)
    assert r.details["dt"] < 0.6 * vf.case_capstan_paper_pi(quick=True).details["dt"]
    assert r.details["ratio_sd"] < 0.05 * r.reference, r.note


@pytest.mark.slow
def test_capstan_with_every_friction_moment_chatters():
    """Why the default is "torsion" (docs/verification.md, "Friction moments"): with every
    moment of the friction (``friction_moments = "full"``) the wrap of the pipeline's
    fibre at the paper's μ does not slide steadily — its nodes' bending rotations take
    up the slip, the pulling force fluctuates and falls far short of the capstan law;
    without the bending moments ("torsion", "none") it holds the law."""
    out = {}
    for mom in ("full", "torsion", "none"):
        with single_thread():
            out[mom] = vf._capstan_run(math.pi, "fibre", True, setup=vf.PIPELINE,
                                       contact_kw={"friction_moments": mom})
    ref = vf.capstan_reference(math.pi, "fibre", setup=vf.PIPELINE)
    full_ref = vf.capstan_reference(math.pi, "fibre", setup=vf.PIPELINE, moments="full")
    assert out["full"]["ratio"] < 0.85 * full_ref
    assert out["full"]["wrap_spin"] > 20 * out["full"]["spin_kinematic"]
    for mom in ("torsion", "none"):
        assert out[mom]["ratio"] == pytest.approx(ref, rel=0.02), mom
        assert out[mom]["ratio_sd"] < 0.02 * ref
        assert out[mom]["wrap_spin"] < 3 * out[mom]["spin_kinematic"]
    # the torsion-only moments vanish here: about the bending axis, not the fibre's own
    assert out["torsion"]["ratio"] == pytest.approx(out["none"]["ratio"], rel=1e-6)


def test_open_findings_in_the_table_and_the_exit_code(capsys, monkeypatch):
    from fibredyn import verify
    from fibredyn.verify.harness import CaseResult, format_table

    ok = CaseResult("a", 1.0, 1.0, 0.0, 0.01, True, unit="1")
    open_ = CaseResult("b", 1.0, 0.5, 0.5, 0.01, False, unit="1", open_finding="known")
    bad = CaseResult("c", 1.0, 0.5, 0.5, 0.01, False, unit="1")
    table = format_table([ok, open_])
    assert "FAIL (open)" in table and "1 FAIL (open)" in table and "1/2 passed" in table
    assert "FAIL (open)" not in format_table([ok, bad])
    for results, rc in (([ok, open_], 0), ([ok, open_, bad], 1)):
        monkeypatch.setattr(verify, "run_all", lambda **kw: results)  # noqa: B023
        assert verify.main([]) == rc
    capsys.readouterr()


def test_capstan_reference_is_the_thick_fibre_capstan_law():
    from fibredyn.verify.references import capstan_ratio

    assert capstan_ratio(0.3, math.pi) == pytest.approx(math.exp(0.3 * math.pi), rel=1e-15)
    # every friction moment: the friction at the drum surface R, the tension on the fibre
    # axis R + r; the default torsion-only moments: the textbook law
    assert vf.capstan_reference(math.pi, "fibre", moments="full") == pytest.approx(
        math.exp(0.3 * math.pi / 1.025), rel=1e-12)
    assert vf.capstan_reference(math.pi, "fibre") == pytest.approx(
        math.exp(0.3 * math.pi), rel=1e-12)
    with pytest.raises(ValueError, match="mu"):
        capstan_ratio(-0.1, 1.0)
    with pytest.raises(ValueError, match="theta"):
        capstan_ratio(0.1, float("nan"))
    with pytest.raises(ValueError, match="radius"):
        capstan_ratio(0.1, 1.0, 0.0, 1.0)


def test_capstan_sticks_below_the_static_limit():
    r = vf.case_capstan_stick(quick=True)
    _ok(r)
    # the load came on with some micro-slip, then the wrap stopped
    assert r.details["travel"] > 10 * r.details["creep"]


def test_contact_damping_is_booked_apart_from_friction():
    r = vc.case_damping_energy(quick=True)
    _ok(r)
    assert r.details["friction_work"] == 0.0
    assert r.details["contact_damping_work"] > 0.05 * r.details["e0"]
    assert r.details["energy_error"] < 0.03


def test_normal_damping_acts_both_ways_and_never_pulls():
    from fibredyn.contact._forces import _damped_normal

    kn, pen, c, dt = 2.0, 0.01, 0.5, 1e-3
    # closing (v_n < 0): more force; opening: less; dissipation >= 0 both ways
    f_close, w_close = _damped_normal(kn, pen, -0.01, c, dt)
    f_open, w_open = _damped_normal(kn, pen, 0.01, c, dt)
    assert f_close == pytest.approx(kn * pen + c * 0.01)
    assert f_open == pytest.approx(kn * pen - c * 0.01)
    assert w_close == pytest.approx(c * 0.01**2 * dt) and w_open == pytest.approx(w_close)
    # fast opening: clipped at 0 (no adhesion), the dashpot work is F_el·v_n·dt
    f, w = _damped_normal(kn, pen, 1.0, c, dt)
    assert f == 0.0 and w == pytest.approx(kn * pen * 1.0 * dt)


def test_rigid_plane_and_sphere_have_normal_damping():
    from fibredyn import ElastoPlastic, RigidPlane, RigidSphere
    from fibredyn.bc import NodalMotion
    from fibredyn.contact.beam_contact import DEFAULT_DAMPING_RATIO

    for make in (lambda: RigidPlane(point=(0, 0, 0), normal=(0, 1, 0)),
                 lambda: RigidSphere((0.0, -3.0, 0.0), 3.0)):
        m = Model()
        m.add_fibre(np.array([[-2.0, 0.32, 0.0], [2.0, 0.32, 0.0]]), 0.6,
                    ElastoPlastic.elastic(20.77), element_length=1.0)
        body = make()
        assert body.damping_ratio == DEFAULT_DAMPING_RATIO
        sim = Simulation(m, CentralDifference(), contact=[body],
                         constraints=[NodalMotion(np.arange(m.n_nodes), dofs="y",
                                                  velocity=-1.0, until=0.03, name="drop")],
                         failure=False, history_every=10)
        sim.run(t_end=0.1)
        h = sim.histories()
        assert h["contact_damping_work"][-1] > 0 and h["friction_work"][-1] == 0.0
        # (the booked dashpot work uses the last half step's velocity: exact in
        # sustained contact, an estimate within a few-step impact like this one; the
        # sphere's balance in this drop is off by ~20 % without any damping as well,
        # so only the plane's is checked here)
        if isinstance(body, RigidPlane):
            assert sim.energy_error() < 0.02
    with pytest.raises(ValueError, match="plane.damping_ratio"):
        RigidPlane(damping_ratio=1.5)
    with pytest.raises(ValueError, match="sphere.damping_ratio"):
        RigidSphere((0, 0, 0), 1.0, damping_ratio=-0.1)


def test_contact_settings_come_from_the_case_configuration():
    from fibredyn.config import CaseConfig, ConfigError, apply_overrides, default_config_text
    from fibredyn.contact.beam_contact import DEFAULT_DAMPING_RATIO, DEFAULT_TANGENTIAL_RATIO

    c = CaseConfig()
    assert c.contact.damping_ratio == DEFAULT_DAMPING_RATIO
    assert c.contact.tangential_ratio == DEFAULT_TANGENTIAL_RATIO
    c2 = apply_overrides(c, {"contact.damping_ratio": 0.5, "contact.tangential_ratio": 0.2,
                             "contact.plane_damping_ratio": 0.4,
                             "contact.plane_tangential_ratio": 0.3,
                             "contact.friction_moments": "none"})
    ten = c2.to_tensile_options().contact
    dep = c2.to_deposition_options().contact
    assert ten == dep
    assert ten.beam() == {"damping_ratio": 0.5, "tangential_ratio": 0.2,
                          "friction_moments": "none", "work_of_adhesion": 0.0,
                          "adhesion_range": c.contact.adhesion_range}
    assert c.contact.friction_moments == "torsion"
    with pytest.raises(ConfigError, match="friction_moments"):
        apply_overrides(c, {"contact.friction_moments": "axes"})
    assert ten.rigid() == {"damping_ratio": 0.4, "tangential_ratio": 0.3}
    text = default_config_text()
    for key in ("damping_ratio", "tangential_ratio", "plane_damping_ratio",
                "plane_tangential_ratio", "friction_moments"):
        assert f"\n{key} = " in text
    for key, bad, allowed in (("damping_ratio", 1.5, "<= 1"), ("tangential_ratio", 0, "> 0"),
                              ("plane_damping_ratio", -0.1, ">= 0")):
        with pytest.raises(ConfigError, match=rf"contact\.{key} = {bad}.*{allowed}"):
            apply_overrides(c, {f"contact.{key}": bad})


def _rolling_run(moments: str) -> dict:
    """Fibre B (a rigid body free to spin about its own axis, z) pressed onto the fixed
    fibre A and moved along A's axis (x) at 0.1 m/s: it can roll instead of sliding."""
    from fibredyn.bc import Fixed, PointLoad, RigidBody
    from fibredyn.contact.beam_contact import Friction
    from fibredyn.verify.setups import LOAD, crossed_pair, fibre_nodes, smooth

    model = crossed_pair(xc=0.0, length_b=3.0)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    dt = Simulation(model, CentralDifference(), failure=False).dt
    t_load, t_set, t_ramp, v = 1500 * dt, 3000 * dt, 0.5, 0.1
    body = RigidBody(b, {"x": lambda t: v * smooth(t, t_set, t_set + t_ramp), "z": 0.0,
                         "rx": 0.0, "ry": 0.0}, name="B")
    sim = Simulation(model, CentralDifference(),
                     contact=[BeamContact(friction=Friction(), friction_moments=moments)],
                     constraints=[Fixed(a, name="A"), body],
                     loads=[PointLoad(b, "y", -LOAD / len(b),
                                      history=lambda t: smooth(t, 0.0, t_load))],
                     failure=False, history_every=20)
    with single_thread():
        sim.run(t_end=t_set + t_ramp + 2.0)
    h = sim.histories()
    late = h["time"] > t_set + t_ramp + 1.0
    return {"fx": float(np.abs(h["B.fx"][late]).mean()),
            "spin": float(np.median(sim.state.w[b, 2])), "v": v, "err": sim.energy_error()}


def test_a_fibre_rolls_on_another_with_torsion_moments():
    """A fibre free to spin about its own axis and moved along the fibre it lies on
    rolls (ω = V/r, no slip): with the default torsion moments the friction force it
    needs is below 0.1 % of μN (measured 4e-7); with the friction at the axes it slides
    against the full μ(v)·N."""
    from fibredyn.contact.settings import Friction
    from fibredyn.verify.setups import LOAD, D

    mu = Friction().mu(0.1)
    out = {m: _rolling_run(m) for m in ("torsion", "none")}
    roll, slide = out["torsion"], out["none"]
    assert slide["fx"] == pytest.approx(mu * LOAD, rel=0.03)
    assert roll["fx"] < 1e-3 * mu * LOAD
    assert abs(roll["spin"]) == pytest.approx(roll["v"] / (0.5 * D), rel=1e-3)
    assert abs(slide["spin"]) < 1e-6
    for r in out.values():
        assert abs(r["err"]) < 0.01


@pytest.mark.parametrize("moments", ["full", "torsion", "none"])
def test_friction_moments_are_work_conjugate_to_the_slip(moments):
    """For every friction-moment mode the power of the friction's nodal forces and
    moments, Σ f·v + M·ω, is that of the tangential force on the slip velocity the
    kernel uses, −f_t·v_slip (so the energy balance books the friction work exactly),
    and the node-range split of the parallel scatter gives the same sums as one range."""
    from fibredyn.contact._forces import distribute_friction, surface_velocity
    from fibredyn.contact.settings import FRICTION_MOMENTS

    code = FRICTION_MOMENTS.index(moments)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.normal(size=(4, 3))
        v = rng.normal(size=(4, 3))
        w = rng.normal(size=(4, 3))
        s, t = rng.uniform(size=2)
        ri, rj = rng.uniform(0.1, 0.5, size=2)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        sp = rng.normal(size=3)
        sp -= (sp @ n) * n
        vt, wi, wj = np.empty(3), np.empty(3), np.empty(3)
        surface_velocity(x, v, w, 0, 1, 2, 3, s, t, ri, rj, n, code, vt, wi, wj)
        f = np.zeros((4, 6))
        distribute_friction(f, x, 0, 1, 2, 3, s, t, ri, rj, 0.0, n, sp, 0, 4, code)
        power = float((f[:, :3] * v).sum() + (f[:, 3:] * w).sum())
        assert power == pytest.approx(-float(sp @ vt), rel=1e-12, abs=1e-12)
        g = np.zeros((4, 6))
        for lo, hi in ((0, 1), (1, 3), (3, 4)):
            distribute_friction(g, x, 0, 1, 2, 3, s, t, ri, rj, 0.0, n, sp, lo, hi, code)
        assert np.array_equal(f, g)
        if moments == "none":
            assert not np.any(f[:, 3:])
        if moments == "torsion":  # each element's moment lies along its own axis
            for a, b in ((0, 1), (2, 3)):
                e = x[b] - x[a]
                for node in (a, b):
                    assert np.linalg.norm(np.cross(f[node, 3:], e)) <= 1e-12 * (
                        1.0 + np.linalg.norm(f[node, 3:]) * np.linalg.norm(e))
