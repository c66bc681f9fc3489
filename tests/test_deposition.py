"""Deposition (issue 4): ends on the substrate, bounded penetration, contacts formed."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.materials import pan_table1
from fibredyn.network.generate import generate_network
from fibredyn.network.stats import count_fibre_contacts
from fibredyn.procedures.deposit import DepositionOptions, deposit


@pytest.fixture(scope="module")
def deposited():
    net = generate_network(cell=(40.0, 40.0), n_fibres=6, element_length=2.0, seed=3)
    res = deposit(net, [pan_table1()], DepositionOptions(velocity=10.0,
                                                          settle_time=0.5, final_settle_time=2.0))
    return net, res


def test_every_end_on_lowest_plane(deposited):
    net, res = deposited
    d = res.network
    y_sub = d.meta["y_substrate"]
    blocked = {(b["fibre"], b["end"]) for b in res.blocked_ends}
    for f in range(d.n_fibres):
        p = d.fibre_points(f)
        r = 0.5 * d.diameter[f]
        for k, end in enumerate((p[0], p[-1])):
            if (f, k) in blocked:  # resting on another fibre's end: above the substrate
                assert end[1] > y_sub + r
                continue
            # resting on the substrate: centre at y_sub + r within 5 % of the diameter
            assert abs(end[1] - (y_sub + r)) < 0.05 * d.diameter[f] + 1e-9


@pytest.mark.parametrize("active", [True, False])
def test_ends_move_only_down_unless_they_may_slide(active):
    """The paper's displacement boundary condition: an end keeps its x–z place on the
    cell boundary (``end_slide = False``); with ``end_slide`` it may move along its
    cell side only."""
    net = generate_network(cell=(30.0, 30.0), n_fibres=4, element_length=2.0, seed=5)
    opt = DepositionOptions(velocity=10.0, settle_time=0.3, final_settle_time=0.3,
                            active_set=active)
    ends = np.array([[net.fibre_ptr[f], net.fibre_ptr[f + 1] - 1] for f in range(net.n_fibres)])
    held = deposit(net, [pan_table1()], opt).network.points[ends.ravel()]
    assert np.abs(held[:, [0, 2]] - net.points[ends.ravel()][:, [0, 2]]).max() < 1e-12
    slid = deposit(net, [pan_table1()], opt.replace(end_slide=True)).network.points
    moved = np.abs(slid[ends.ravel()] - net.points[ends.ravel()])
    assert moved[:, [0, 2]].max() > 1e-6          # some end slid ...
    assert (moved[:, [0, 2]].min(axis=1) < 1e-12).all()  # ... along its side only


def test_fibres_come_down_and_stack(deposited):
    net, res = deposited
    before = net.points[:, 1].max()
    after = res.network.points[:, 1].max()
    assert after < before
    # all material above the substrate within a few diameters (a thin mat)
    y = res.network.points[:, 1]
    assert y.min() > res.network.meta["y_substrate"] + 0.5 * 0.6 * 0.5
    assert after < res.network.meta["y_substrate"] + 6 * 0.6


def test_penetration_bounded_and_contacts_counted(deposited):
    net, res = deposited
    # the solver stops a run beyond 50 % of r_i + r_j; deposition must stay well below
    assert res.max_penetration < 0.5
    sim = res.simulation
    c = sim.contact[0].contacts()
    rr = sim.model.radius[c["i"]] + sim.model.radius[c["j"]]
    assert np.all(-c["gap"] / rr < 0.3)
    # contacts exist and are counted both by the solver and geometrically
    assert res.n_contacts > 0
    geo = count_fibre_contacts(res.network, gap_tol=0.05)
    assert len(geo) > 0
    # the straight initial planes have no contacts at all
    assert len(count_fibre_contacts(net, gap_tol=0.0)) == 0


def test_same_seed_same_deposit():
    net = generate_network(cell=(30.0, 30.0), n_fibres=3, element_length=2.0, seed=5)
    opt = DepositionOptions(velocity=10.0, settle_time=0.3,
                            final_settle_time=0.5)
    a = deposit(net, [pan_table1()], opt).network.points
    b = deposit(net, [pan_table1()], opt).network.points
    assert np.array_equal(a, b)


def test_simultaneous_variant_runs():
    net = generate_network(cell=(30.0, 30.0), n_fibres=3, element_length=2.0, seed=5)
    res = deposit(net, [pan_table1()], DepositionOptions(mode="simultaneous",
                                                          velocity=10.0, final_settle_time=1.0))
    assert res.network.meta["deposition_mode"] == "simultaneous"
    assert len(res.stages) == 1


def test_bad_options_named():
    with pytest.raises(ValueError, match="deposition.velocity"):
        DepositionOptions(velocity=-1.0)
    with pytest.raises(ValueError, match="deposition.mode"):
        DepositionOptions(mode="sideways")


# ---------------------------------------------------------------- active set (issue 14)
def _default_case():
    from fibredyn.config import CaseConfig

    cfg = CaseConfig()
    return cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options()


def _compare(a, b, diameter):
    """(max node distance / diameter, shared fraction of the contact pairs)."""
    d = np.linalg.norm(a.network.points - b.network.points, axis=1).max() / diameter
    pa = {tuple(p) for p in np.asarray(a.contact_pairs).tolist()}
    pb = {tuple(p) for p in np.asarray(b.contact_pairs).tolist()}
    shared = len(pa & pb) / max(len(pa | pb), 1)
    return d, shared, pa, pb


def _equivalence(net, mats, opt):
    """(active set, full integration, full integration of the network moved by a random
    1e-9 µm): the third run measures how far two full integrations that differ only by
    round-off drift apart (with sliding ends the procedure was chaotic, 0.3–1 D; with
    the ends held it is not)."""

    act = deposit(net, mats, opt)
    fopt = opt.replace(active_set=False)
    full = deposit(net, mats, fopt)
    rng = np.random.default_rng(1)
    moved = net.with_points(net.points + 1e-9 * rng.standard_normal(net.points.shape))
    return act, full, deposit(moved, mats, fopt)


def _check_equivalence(net, mats, opt):
    D = float(net.diameter.mean())
    act, full, pert = _equivalence(net, mats, opt)
    d, shared, pa, pb = _compare(act, full, D)
    d0, shared0, _, _ = _compare(pert, full, D)
    mean = float(np.linalg.norm(act.network.points - full.network.points, axis=1).mean()) / D
    # with the ends held (the paper's boundary condition) the procedure is no longer
    # chaotic: round-off moves nodes by 0.016 D on the mean at 30 fibres (viscous
    # damping alone: 0.007 D; with sliding ends 0.11-0.14 D), 0.055 D on the 6-fibre
    # case with the contact end-block rule (reaction rule 0.037 D: where an end
    # slides past another one the contact threshold is a sharper switch); the largest
    # distance is the last fibre, which creeps on top of the mat (a rolling mode the
    # local damping does not act on) until the final settle counts as at rest (0.67 D
    # measured; viscous alone 0.03 D)
    mean0 = float(np.linalg.norm(pert.network.points - full.network.points,
                                 axis=1).mean()) / D
    assert mean0 <= 0.08, f"round-off moved nodes by {mean0:.3f} D on the mean: chaotic"
    assert d0 <= 1.0, f"round-off moved a node by {d0:.3f} D"
    # the brief's 0.1 D holds for the mean; the largest distance, 0.13-0.35 D measured
    # (docs/performance.md), comes from the held collar even when nothing sleeps
    assert mean <= 0.1, f"active set: mean node distance {mean:.3f} D from full"
    assert d <= 0.5, f"active set: {d:.3f} D from full; round-off: {d0:.3f} D"
    assert shared >= 0.95, f"pairs shared {shared:.2f} (round-off {shared0:.2f})"
    return act, full


@pytest.mark.slow
def test_active_set_matches_full_integration_small():
    net = generate_network(cell=(40.0, 40.0), n_fibres=6, element_length=2.0, seed=3)
    _check_equivalence(net, [pan_table1()], DepositionOptions(
        velocity=10.0, settle_time=0.5, final_settle_time=1.0))


@pytest.mark.slow
def test_active_set_matches_full_integration_default_case():
    """The paper's case 2 (10 fibres)."""
    net, mats, opt = _default_case()
    assert opt.active_set and opt.mode == "sequential"
    _check_equivalence(net, mats, opt)


@pytest.mark.slow
def test_active_set_matches_full_integration_30_fibres_and_tensile():
    """30 fibres in the paper's cell: positions, contacts and the tensile max force."""
    from fibredyn.config import CaseConfig
    from fibredyn.procedures.tensile import tensile_test

    cfg = CaseConfig.model_validate({"network": {"n_fibres": 30}})
    net, mats, opt = cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options()
    act, full = _check_equivalence(net, mats, opt)
    topt = cfg.to_tensile_options()
    fa = tensile_test(act.network, mats, topt).summary["max_force_mN"]
    fb = tensile_test(full.network, mats, topt).summary["max_force_mN"]
    assert abs(fa - fb) <= 0.02 * abs(fb), f"max force {fa:.4g} vs {fb:.4g} mN"


@pytest.mark.slow
@pytest.mark.parametrize("n_fibres", [10, 30])
def test_relative_wake_matches_full_integration(n_fibres):
    """``deposition.wake_relative = 1`` (off by default) holds the same equivalence
    bounds as the default at 10 and 30 fibres (docs/performance.md, "What a falling fibre
    touches": at 300 fibres it leaves the mat looser, which is why it is off)."""
    from fibredyn.config import CaseConfig

    cfg = CaseConfig.model_validate({"network": {"n_fibres": n_fibres},
                                     "deposition": {"wake_relative": 1.0}})
    opt = cfg.to_deposition_options()
    assert opt.wake_relative == 1.0
    _check_equivalence(cfg.generate_network(), cfg.to_materials(), opt)


@pytest.mark.slow
def test_local_damping_and_faster_pull_keep_the_tensile_result():
    """The defaults since the local damping (λ = 0.5, ends at 20 m/s) against the
    deposition before it (no local damping, 5 m/s), 30 fibres: another path to rest,
    so other node positions (mean 0.13 D measured), but the same mat — tensile max
    force within 2 % and the contacts within 10 % (docs/performance.md, three seeds:
    max force −0.5 to +0.3 %, contacts −3.6 to +5.6 %)."""
    from fibredyn.config import CaseConfig
    from fibredyn.procedures.tensile import tensile_test

    cfg = CaseConfig.model_validate({"network": {"n_fibres": 30}})
    net, mats, opt = cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options()
    assert opt.local_damping == 0.5 and opt.velocity == 20.0
    new = deposit(net, mats, opt)
    old = deposit(net, mats, opt.replace(local_damping=0.0, velocity=5.0))
    assert new.n_steps < 0.5 * old.n_steps
    assert abs(new.n_contacts - old.n_contacts) <= 0.10 * old.n_contacts
    topt = cfg.to_tensile_options()
    fa = tensile_test(new.network, mats, topt).summary["max_force_mN"]
    fb = tensile_test(old.network, mats, topt).summary["max_force_mN"]
    assert abs(fa - fb) <= 0.02 * abs(fb), f"max force {fa:.4g} vs {fb:.4g} mN"


def _small():
    net = generate_network(cell=(30.0, 30.0), n_fibres=4, element_length=2.0, seed=5)
    return net, [pan_table1()], DepositionOptions(velocity=10.0, settle_time=0.3,
                                                   final_settle_time=0.5)


def test_sleeping_nodes_do_not_move():
    from fibredyn.procedures.active_set import ActiveSetDeposition

    net, mats, opt = _small()
    run = ActiveSetDeposition(net, mats, opt, None)
    moved_any = False
    while not run.store.done.all():
        group = run.next_group()
        x0 = run.store.x.copy()
        R0 = run.store.R.copy()
        run.stage(group, run.store.done.sum() + len(group) == run.F)
        still = np.setdiff1d(np.arange(x0.shape[0]), run.last_active)
        assert np.array_equal(run.store.x[still], x0[still])
        assert np.array_equal(run.store.R[still], R0[still])
        moved_any |= bool(np.any(run.store.x[run.last_active] != x0[run.last_active]))
    assert moved_any


def test_checkpoint_resume_is_bit_identical(tmp_path):
    net, mats, opt = _small()
    ref = deposit(net, mats, opt)
    ck = tmp_path / "dep.npz"

    class Stop(Exception):
        pass

    seen = []

    def kill(rec):
        seen.append(rec)
        if len(seen) == 2:
            raise Stop

    with pytest.raises(Stop):
        deposit(net, mats, opt, checkpoint_path=ck, checkpoint_every_s=0.0, on_stage=kill)
    assert ck.is_file()
    res = deposit(net, mats, opt, checkpoint_path=ck, resume=True)
    assert np.array_equal(res.network.points, ref.network.points)
    assert res.n_steps == ref.n_steps and res.stages == ref.stages
    assert res.blocked_ends == ref.blocked_ends
    assert not ck.exists()  # removed once the deposition is done
    # a checkpoint of other options is refused, naming the file
    seen.clear()
    with pytest.raises(Stop):
        deposit(net, mats, opt, checkpoint_path=ck, checkpoint_every_s=0.0, on_stage=kill)

    from fibredyn.io.checkpoint import CheckpointError
    with pytest.raises(CheckpointError, match="dep.npz"):
        deposit(net, mats, opt.replace(reach=6.0), checkpoint_path=ck, resume=True)


def test_checkpoints_of_the_version_before_wake_relative_still_resume():
    """With the friction moments of that version (``"full"``) the fingerprint of the
    default case's deposition is the one the version before ``wake_relative`` wrote
    into its checkpoints (3ea6974), so those still resume; with the option on, or with
    today's default torsion-only moments (other physics), it differs."""
    from fibredyn.procedures.active_set import _fingerprint

    net, mats, opt = _default_case()
    old = opt.replace(contact=opt.contact.model_copy(update={"friction_moments": "full"}))
    assert _fingerprint(net, mats, old, 0.0).startswith("cbb5cf499e410b81")
    assert not _fingerprint(net, mats, old.replace(wake_relative=0.2), 0.0).startswith(
        "cbb5cf499e410b81")
    assert not _fingerprint(net, mats, opt, 0.0).startswith("cbb5cf499e410b81")


def test_active_set_options_named():
    with pytest.raises(ValueError, match="deposition.reach"):
        DepositionOptions(reach=0.0)
    with pytest.raises(ValueError, match="deposition.wake_force"):
        DepositionOptions(wake_force=-1.0)
    with pytest.raises(ValueError, match="deposition.wake_relative"):
        DepositionOptions(wake_relative=-0.5)


def test_relative_wake_ignores_a_redistributed_load_not_a_new_touch():
    """wake_relative: a node under load wakes when its contact force changes by more than
    max(wake_force, wake_relative·|F0|); a node that carried nothing wakes at wake_force."""
    from types import SimpleNamespace

    from fibredyn.procedures.active_set import _Monitor

    f_con = np.zeros((3, 6))
    f_con[0, 1] = 1e-3          # node 0 carries 1e-3 mN of the mat above it
    sim = SimpleNamespace(state=SimpleNamespace(f_con=f_con, t=0.0))
    watch = np.array([0, 1])
    for relative, woken in ((0.0, [0, 1]), (1.0, [1]), (0.4, [0, 1])):
        mon = _Monitor([], watch, 0.02, True, "contact", relative)
        f_con[0, 1], f_con[1, 1] = 1e-3, 0.0
        mon.maybe_record(sim)                      # the reference forces
        f_con[0, 1] += 5e-4                         # +50 % on the loaded node
        f_con[1, 1] += 2e-5                         # a touch on the free node
        assert mon.woken(sim, 1e-5)
        assert mon.woken_nodes.tolist() == woken, relative
    # the holding rule compares the holding forces (reactions) and ignores wake_relative
    react = np.zeros((3, 6))
    react[0, 1] = 1e-3
    sim.state.react = react
    mon = _Monitor([], watch, 0.02, False, "contact", 1.0)
    mon.maybe_record(sim)
    react[0, 1] += 5e-4
    assert mon.woken(sim, 1e-5) and mon.woken_nodes.tolist() == [0]


def test_window_reaches_in_3d_and_under_the_ends(monkeypatch):
    """The 3D active window of a falling fibre (``WINDOW_3D``): nodes of released
    fibres within reach in 3D of a falling node, or within reach (x–z) of a falling
    end at any depth — and every node within reach in 3D is in it; with wake = "holding" the window
    is the whole x–z column."""
    from scipy.spatial import cKDTree

    from fibredyn.procedures import active_set
    from fibredyn.procedures.active_set import ActiveSetDeposition

    monkeypatch.setattr(active_set, "WINDOW_3D", True)
    net, mats, opt = _small()
    assert opt.wake == "contact"
    run = ActiveSetDeposition(net, mats, opt, None)
    for _ in range(2):
        run.stage(run.next_group(), False)
    falling = run.fibre_nodes_of(run.next_group())
    win = run.window(falling)
    x = run.store.x
    released = run.store.released[run.node_fibre]
    assert win.size and released[win].all()
    d3, _ = cKDTree(x[falling]).query(x)
    ends = falling[run.is_end[falling]]
    dxz, _ = cKDTree(x[ends][:, [0, 2]]).query(x[:, [0, 2]])
    ok = (d3 <= opt.reach + 1e-9) | (dxz <= opt.reach + 1e-9)
    assert ok[win].all()
    must = np.nonzero(released & (d3 <= opt.reach - 1e-6))[0]
    assert np.isin(must, win).all()
    monkeypatch.setattr(active_set, "WINDOW_3D", False)
    dxz_f, _ = cKDTree(x[falling][:, [0, 2]]).query(x[:, [0, 2]])
    col = np.nonzero(released & (dxz_f <= opt.reach - 1e-6))[0]
    assert np.isin(col, run.window(falling)).all()


@pytest.mark.parametrize("variant", [False, True])
def test_trace_accounts_for_every_step(variant):
    net, mats, opt = _small()
    res = deposit(net, mats, opt.replace(wake="contact" if variant else "holding"))
    assert len(res.trace) == len(res.stages)
    assert sum(t["steps_fall"] + t["steps_settle"] for t in res.trace) == res.n_steps
    if variant:
        assert res.trace[-1]["active_nodes"] == net.n_points  # the last stage settles all


@pytest.mark.parametrize("rule,block", [("contact", 0.02), ("reaction", 0.002)])
@pytest.mark.parametrize("active_set", [True, False])
def test_compiled_blocks_give_the_same_deposition(monkeypatch, active_set, rule, block):
    """The deposition in compiled blocks (the collector pull applied inside them, the
    end-block watch ending a block at the step an end is pushed: its contact force or
    its reaction) gives the same bits as the step-by-step deposition, ends blocked at
    the same steps; the active set (``_Pull``, ``_Monitor``) and the full integration
    (point loads, ``_Watch``)."""
    from fibredyn import solver

    net, mats, opt = _small()
    if rule == "contact":  # ends that land on other ends at the default threshold
        net = generate_network(cell=(20.0, 20.0), n_fibres=8, element_length=2.0, seed=1)
    # (the reaction rule: a low threshold, so that ends are blocked on the way)
    opt = opt.replace(active_set=active_set, end_block=rule, end_block_force=block)
    steps: list[int] = []
    real = solver.run_steps

    def counting(*args):
        r = real(*args)
        steps.append(int(r[0]))
        return r

    monkeypatch.setattr(solver, "run_steps", counting)
    a = deposit(net, mats, opt)
    assert sum(steps) > 0.95 * a.n_steps  # the blocks did run
    monkeypatch.setattr(solver.Simulation, "compiled_blocks", False)
    steps.clear()
    b = deposit(net, mats, opt)
    assert not steps
    assert len(a.blocked_ends) > 0
    assert a.blocked_ends == b.blocked_ends
    assert np.array_equal(a.network.points, b.network.points)
    assert a.n_steps == b.n_steps and a.stages == b.stages
    assert np.array_equal(a.contact_pairs, b.contact_pairs)
    assert a.max_penetration == b.max_penetration
    sa, sb = a.simulation.state, b.simulation.state
    for k in ("x", "v", "R", "w", "f_con"):
        assert np.array_equal(getattr(sa, k), getattr(sb, k)), k


def test_constant_forces_book_their_work_as_stored_energy():
    """The collector pull's provider: forces on one DOF, work Σ f·(x − x_start)."""
    from fibredyn import Model, Simulation
    from fibredyn.materials import ElastoPlastic
    from fibredyn.nodal_forces import ConstantForces

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(20.77), element_length=2.0)
    pull = ConstantForces(np.array([2, 3]), 1, np.array([-1e-3, -2e-3]))
    sim = Simulation(m, failure=False, contact=[pull], history_every=10**9)
    sim.run(n_steps=50)
    dy = sim.state.x[[2, 3], 1] - m.x0[[2, 3], 1]
    assert dy.max() < 0.0
    w = float(pull.forces @ dy)
    assert sim.state.energy["contact_stored"] == pytest.approx(w, rel=1e-12)
    assert sim.timings["compiled_steps"] >= 49
    with pytest.raises(ValueError, match="dof"):
        ConstantForces(np.array([1]), 4, np.array([1.0]))


@pytest.mark.slow
def test_pinned_earlier_deposition_is_the_published_one():
    """The pins of the published study files (sliding ends, holding-force wake, sleep on
    the end speed, every friction moment) give the earlier default deposition of case 2
    bit for bit: the points md5 and step count recorded in docs/performance.md (compiled
    blocks section)."""
    import hashlib

    net, mats, opt = _default_case()
    full = opt.contact.model_copy(update={"friction_moments": "full"})
    res = deposit(net, mats, opt.replace(end_slide=True, wake="holding", sleep_speed=0.01,
                                         sleep_window=0.0, local_damping=0.0, velocity=5.0,
                                         end_block="reaction", contact=full))
    assert res.n_steps == 33600
    assert hashlib.md5(res.network.points.tobytes()).hexdigest().startswith("6200d2ae")


def test_published_study_files_pin_the_earlier_deposition():
    """Every study file whose results are published (docs/paper.md, README) pins the
    deposition and test rate they were made with, and the friction moments of that time
    (every moment, "full"), but the density study, rerun with today's (2026-12-24); the
    five realizations of case 2 are redrawn with the current defaults
    (docs/make_images.py) and pin nothing."""
    from pathlib import Path

    from fibredyn.study import load_study

    root = Path(__file__).resolve().parents[1] / "examples"
    pinned = ["density_study", "paper_break_refinement", "paper_break_refinement_pinned",
              "paper_calibration", "paper_calibration_refine", "paper_fragments",
              "paper_grips", "paper_orientations", "paper_table2", "paper_table2_positions",
              "quasistatic_study", "convergence"]
    for name in pinned:
        for run in load_study(root / f"{name}.toml").runs():
            d, t = run.config.deposition, run.config.test
            assert (d.end_slide, d.wake, d.sleep_speed, d.sleep_window, d.local_damping,
                    d.velocity, d.end_block) == (True, "holding", 0.01, 0.0, 0.0, 5.0,
                                                 "reaction"), name
            if name != "quasistatic_study":  # which compares rates up to 0.4 /µs
                assert t.strain_rate is not None and t.strain_rate <= 0.1, name
            moments = run.config.contact.friction_moments
            assert moments == ("torsion" if name == "density_study" else "full"), name
    from fibredyn.procedures.deposit import DepositionConfig
    from fibredyn.procedures.tensile import TestConfig

    # made with held ends and the window-mean sleep, before the local damping
    for run in load_study(root / "quasistatic_study_30.toml").runs():
        d = run.config.deposition
        assert (d.end_slide, d.local_damping, d.velocity, d.end_block) == (False, 0.0, 5.0,
                                                                          "reaction")
        assert run.config.contact.friction_moments == "full"
    # made with local damping and 20 m/s, before the contact end-block rule
    for run in load_study(root / "quasistatic_study_300_reaction_rule.toml").runs():
        assert run.config.deposition.end_block == "reaction"
        assert run.config.contact.friction_moments == "full"
    # its rerun: every deposition setting at today's default
    for run in load_study(root / "quasistatic_study_300.toml").runs():
        assert run.config.deposition == DepositionConfig()
        assert run.config.contact.friction_moments == "full"
    for run in load_study(root / "paper_realizations.toml").runs():
        assert run.config.deposition == DepositionConfig()
        assert run.config.contact == type(run.config.contact)()
        assert run.config.test.strain_rate == TestConfig().strain_rate


def test_xz_grid_candidates_cover_every_node_in_reach_once():
    from fibredyn.procedures._xz_grid import XZGrid

    rng = np.random.default_rng(4)
    xz = rng.uniform(-20.0, 120.0, (3000, 2))
    grid = XZGrid(xz, 2.5)
    for radius in (0.7, 2.5, 5.0, 11.0):
        pts = rng.uniform(0.0, 100.0, (int(rng.integers(1, 60)), 2))
        c = grid.candidates(pts, radius)
        assert np.unique(c).size == c.size
        d = np.linalg.norm(xz[:, None, :] - pts[None], axis=2).min(axis=1)
        assert set(np.nonzero(d <= radius)[0]) <= set(c.tolist())
    assert grid.candidates(np.array([[1e4, 1e4]]), 1.0).size == 0


def test_xz_grid_candidates_in_cell_key_order():
    """The compiled candidates are the cells' nodes in ascending cell key order (within
    a cell in binning order), as the NumPy form (the sorted unique keys of the cells
    around the points) gives them: the order the collar and the window see."""
    from fibredyn.procedures._xz_grid import XZGrid

    rng = np.random.default_rng(11)
    for _ in range(30):
        n = int(rng.integers(1, 500))
        xz = rng.uniform(-40.0, 140.0, (n, 2))
        ids = rng.choice(10**6, n, replace=False)  # unsorted: binning order ≠ id order
        grid = XZGrid(xz, 2.5, ids)
        pts = rng.uniform(-50.0, 150.0, (int(rng.integers(1, 80)), 2))
        r = float(rng.uniform(0.1, 9.0))
        k = int(np.ceil(r / 2.5))
        ij = np.unique(np.floor(pts / 2.5).astype(np.int64), axis=0)
        d = np.arange(-k, k + 1)
        off = np.stack([a.ravel() for a in np.meshgrid(d, d, indexing="ij")], axis=1)
        q = np.unique(XZGrid._keys((ij[:, None, :] + off[None]).reshape(-1, 2)))
        ref = [grid.order[np.searchsorted(grid.keys, v):np.searchsorted(grid.keys, v, "right")]
               for v in q]
        assert np.array_equal(grid.candidates(pts, r), np.concatenate(ref))


def test_within_is_the_k_d_tree_test():
    """The compiled exact test of the active set gives the same set as
    ``cKDTree.query(..., distance_upper_bound=r)`` (strict: a point at distance r is not
    within), in 2D and 3D."""
    from scipy.spatial import cKDTree

    from fibredyn.procedures._near import within

    rng = np.random.default_rng(7)
    for d in (2, 3):
        for _ in range(25):
            pts = rng.uniform(-5.0, 50.0, (int(rng.integers(0, 200)), d))
            q = rng.uniform(-10.0, 60.0, (int(rng.integers(0, 300)), d))
            r = float(rng.uniform(0.2, 9.0))
            ref = (np.isfinite(cKDTree(pts).query(q, distance_upper_bound=r)[0])
                   if len(pts) else np.zeros(len(q), dtype=bool))
            assert np.array_equal(within(pts, q, r), ref)
    assert not within(np.zeros((1, 2)), np.array([[1.0, 0.0]]), 1.0)[0]
    # closer than r, but x / r rounds to cells two apart (492.8 / 7.7 → 63.99…,
    # 500.5 / 7.7 → 65.0): the cells are a hair wider than r
    assert within(np.array([[492.8, 0.0]]), np.array([[500.5, 0.0]]), 7.7)[0]
    # points on a lattice of the radius's multiples, queried just inside and outside
    g = np.arange(-20, 21) * 0.7
    pts = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    q = pts[::7] + np.array([0.7 * (1 - 1e-12), 0.0])
    ref = np.isfinite(cKDTree(pts).query(q, distance_upper_bound=0.7)[0])
    assert np.array_equal(within(pts, q, 0.7), ref)


def test_collar_sees_waiting_fibres_as_the_full_search_does():
    """The collar of a sub-model, built from the grid of the released fibres and the
    low waiting fibres (_waiting_near), is the one a search over every node finds
    (nodes within reach in x–z, then elements whose midpoints are within reach of an
    active element's in 3D), in the first stages, where waiting fibres are close."""
    from scipy.spatial import cKDTree

    from fibredyn.procedures.active_set import ActiveSetDeposition

    net = generate_network(cell=(40.0, 40.0), n_fibres=8, element_length=2.0, seed=3)
    run = ActiveSetDeposition(net, [pan_table1()], DepositionOptions(settle_time=0.3), None)
    conn, x = run.model.conn, run.store.x
    checked = 0
    for _ in range(3):
        group = run.next_group()
        run.stage(group, False)
        active = run.last_active
        reach = run._collar_reach
        d, _ = cKDTree(x[active][:, [0, 2]]).query(x[:, [0, 2]], distance_upper_bound=reach)
        cand = np.nonzero(np.isfinite(d))[0]
        a_el = run._elements_of_nodes(active)
        c_el = np.setdiff1d(run._elements_of_nodes(cand), a_el)
        mid = 0.5 * (x[conn[:, 0]] + x[conn[:, 1]])
        dm, _ = cKDTree(mid[a_el]).query(mid[c_el], distance_upper_bound=reach)
        nb = np.concatenate([active - 1, active + 1])
        f = np.concatenate([run.node_fibre[active]] * 2)
        nb = nb[(nb >= run.fn[f]) & (nb < run.fn[f + 1])]
        ref = np.unique(np.concatenate([nb, conn[c_el[np.isfinite(dm)]].ravel()]))
        got = run._collar(active)
        assert np.array_equal(got, ref)
        checked += int((~run.store.released[run.node_fibre[got]]).sum())
    assert checked > 0  # waiting fibres were in the collar


def test_end_block_rules():
    """The contact rule blocks an end pushed up by a contact force above the bound, or
    pulled down with more than END_PULL_FACTOR times it, but not an end lowered the
    whole way (the substrate's dashpot pushes on it on arrival: up to 0.0099 mN
    measured at a 25 % shorter step); the reaction rule bounds the pull alone."""
    from types import SimpleNamespace

    from fibredyn.procedures.deposit import END_PULL_FACTOR, _EndRamp, block_pushed_ends

    def blocked(rule, f_con_y, react_y, t):
        st = SimpleNamespace(f_con=np.zeros((1, 6)), react=np.zeros((1, 6)))
        st.f_con[0, 1], st.react[0, 1] = f_con_y, react_y
        ramp = _EndRamp(0.0, 1.0, 20.0)       # arrives at t = 0.05 µs
        block_pushed_ends([(0, ramp)], st, t, 0.02, rule)
        return ramp.blocked is not None

    assert blocked("contact", 0.021, 0.0, 0.01)
    assert not blocked("contact", 0.019, 0.0, 0.01)
    assert not blocked("contact", 0.03, 0.0, 0.06)            # arrived: the substrate
    assert not blocked("contact", 0.0, -0.03, 0.01)           # the inertial part
    assert blocked("contact", 0.0, -0.0201 * END_PULL_FACTOR, 0.01)
    assert blocked("reaction", 0.0, -0.021, 0.01)
    assert not blocked("reaction", 0.03, -0.019, 0.01)


@pytest.mark.parametrize("active_set", [True, False])
def test_ends_arriving_on_the_substrate_are_not_blocked(active_set):
    """Two fibres that do not lie on each other's ends, at a 25 % shorter step (the
    substrate's dashpot pushes arriving ends with up to 0.0099 mN there, the start
    of a ramp needs about 0.027 mN): with the default thresholds no end is listed as
    blocked and all four lie on the plane."""
    net = generate_network(cell=(40.0, 40.0), n_fibres=2, element_length=2.0, seed=4)
    opt = DepositionOptions(settle_time=0.3, final_settle_time=0.5, safety=0.6,
                            active_set=active_set)
    res = deposit(net, [pan_table1()], opt)
    assert res.blocked_ends == []
    d = res.network
    h = [d.fibre_points(f)[k][1] - 0.5 * d.diameter[f] - d.meta["y_substrate"]
         for f in range(d.n_fibres) for k in (0, -1)]
    assert np.abs(h).max() < 0.03


def test_ends_are_not_blocked_by_their_own_inertia():
    """At 20 m/s the force that starts an end moving (its inertia and the fibre's wave
    resistance, about 0.02 mN) trips the earlier reaction rule once the time step is
    a little smaller (here: safety 0.6; a 1 000-fibre model's 3.2e-4 µs did it at the
    default safety): the second fibre's ends stop where they start, above the
    substrate, though nothing is under them. The contact rule (the default) pulls
    them down to the lowest plane."""
    net = generate_network(cell=(40.0, 40.0), n_fibres=2, element_length=2.0, seed=3)
    opt = DepositionOptions(settle_time=0.3, final_settle_time=0.5, safety=0.6)
    assert opt.end_block == "contact" and opt.velocity == 20.0
    heights = {}
    for rule in ("contact", "reaction"):
        res = deposit(net, [pan_table1()], opt.replace(end_block=rule))
        d = res.network
        heights[rule] = np.array([d.fibre_points(f)[k][1] - 0.5 * d.diameter[f]
                                  for f in range(d.n_fibres) for k in (0, -1)])
        heights[rule] -= d.meta["y_substrate"]
        if rule == "contact":
            assert res.blocked_ends == []
    assert np.abs(heights["contact"]).max() < 0.03          # all four on the plane
    assert heights["reaction"].max() > 0.5                   # the earlier rule: stuck


def test_ctrl_c_in_the_middle_of_a_stage_keeps_the_finished_stages(tmp_path, monkeypatch):
    """Ctrl-C (here: KeyboardInterrupt raised by the third stage, after part of its
    work) long before the next periodic checkpoint: the state after the second stage is
    written on the way out, and the resumed deposition equals an uninterrupted one bit
    for bit, running only the stages that were not finished."""
    from fibredyn.procedures import active_set

    net, mats, opt = _small()
    ref = deposit(net, mats, opt)
    ck = tmp_path / "dep.npz"
    stage = active_set.ActiveSetDeposition.stage
    calls = []

    def interrupted(self, group, last):
        calls.append(group)
        if len(calls) == 3:
            self._phase(np.arange(4), np.arange(4), self.store.t + 0.01, None)  # some work
            raise KeyboardInterrupt
        return stage(self, group, last)

    monkeypatch.setattr(active_set.ActiveSetDeposition, "stage", interrupted)
    with pytest.raises(KeyboardInterrupt):
        deposit(net, mats, opt, checkpoint_path=ck, checkpoint_every_s=1e9)
    assert ck.is_file()
    monkeypatch.setattr(active_set.ActiveSetDeposition, "stage", stage)
    resumed = []
    res = deposit(net, mats, opt, checkpoint_path=ck, resume=True,
                  on_stage=lambda rec: resumed.append(rec["fibres"]))
    assert resumed[0] == [int(f) for f in calls[2]]  # the interrupted stage again
    assert len(resumed) == len(ref.stages) - 2
    assert np.array_equal(res.network.points, ref.network.points)
    assert res.n_steps == ref.n_steps and res.stages == ref.stages


def test_a_final_settle_that_ends_at_its_cap_says_so(tmp_path):
    """The mat must come to rest in the final settle; when it is still moving at
    ``final_settle_time`` the result carries the diagnosis (energies, fastest node and
    its fibre) and the case pipeline warns with it; a mat at rest gets none."""
    net, mats, opt = _small()
    rested = deposit(net, mats, opt)
    assert rested.not_at_rest is None and rested.rest_warning() is None
    # the rest test needs at least a tenth of settle_time: a shorter cap cannot be met
    short = opt.model_copy(update={"final_settle_time": 0.02 * opt.settle_time})
    capped = deposit(net, mats, short)
    d = capped.not_at_rest
    assert d is not None
    assert d["kinetic_nJ"] > 0 and d["strain_nJ"] > 0 and d["speed_m_per_s"] > 0
    assert 0 <= d["node"] < net.n_points
    assert d["fibre"] == int(np.searchsorted(net.fibre_ptr, d["node"], side="right") - 1)
    msg = capped.rest_warning()
    assert "did not come to rest" in msg and "final_settle_time" in msg
    assert f"fibre {d['fibre']}" in msg
    # a checkpoint written after the final settle keeps the diagnosis for a resume
    from fibredyn.procedures.active_set import ActiveSetDeposition

    run = ActiveSetDeposition(net, mats, short, None)
    while not run.store.done.all():
        group = run.next_group()
        run.stage(group, run.store.done.sum() + len(group) == run.F)
    assert run.not_at_rest is not None
    run.save(tmp_path / "after.npz")
    again = ActiveSetDeposition(net, mats, short, None)
    again.restore(tmp_path / "after.npz")
    assert again.not_at_rest == run.not_at_rest
