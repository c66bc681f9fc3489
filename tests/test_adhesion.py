"""Adhesion between fibres (issue 17, item 2): the cohesive law of
:mod:`fibredyn.contact._adhesion`, the DMT pull-off of crossed fibres
(:mod:`fibredyn.verify.adhesion` cases), its independence of the penalty, adhesive
friction (stuck fibres), the configuration, and W = 0 giving today's forces bit for
bit (the stored pre-adhesion runs of tests/test_stepping_reference.py check the same
against older code)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fibredyn import BeamContact, CentralDifference, Model, Simulation, verify
from fibredyn.bc import Fixed, NodalMotion, PointLoad, RigidBody
from fibredyn.contact._adhesion import (
    SIN_MIN,
    adhesive_normal,
    crossed_cylinder_radius,
    dmt_pull_off,
)
from fibredyn.units import J_PER_M2
from fibredyn.verify import CaseResult, single_thread
from fibredyn.verify import adhesion as va
from fibredyn.verify import harness as vh
from fibredyn.verify import setups as su
from fibredyn.verify.references import dmt_pull_off_crossed

W = 0.1 * J_PER_M2  # 0.1 J/m² in mN/µm


@pytest.fixture(scope="module", autouse=True)
def _serial_and_fresh():
    """One Numba thread (as ``fibredyn verify``), the case cache emptied around."""
    verify.clear_cache()
    with single_thread():
        yield
    verify.clear_cache()


# ---------------------------------------------------------------------------- the law
def test_unit_conversion():
    # 1 J/m² = 1 N/m = 1e3 mN / 1e6 µm
    assert J_PER_M2 == pytest.approx(1e3 / 1e6, rel=1e-15)


def test_cohesive_law_values_continuity_and_potential():
    fp, rng = 2.0e-4, 0.01
    assert adhesive_normal(-0.003, fp, rng) == pytest.approx((fp, fp * (-0.003 - 0.005)))
    assert adhesive_normal(0.0, fp, rng) == pytest.approx((fp, -0.5 * fp * rng))
    assert adhesive_normal(0.5 * rng, fp, rng)[0] == pytest.approx(0.5 * fp)
    assert adhesive_normal(rng, fp, rng) == (0.0, 0.0)
    assert adhesive_normal(2 * rng, fp, rng) == (0.0, 0.0)
    # the attraction F_a pulls towards smaller gaps: dU/dg = +F_a (central differences),
    # U continuous at 0 and at δ_a
    g = np.linspace(-0.02, 0.02, 401)
    u = np.array([adhesive_normal(x, fp, rng)[1] for x in g])
    f = np.array([adhesive_normal(x, fp, rng)[0] for x in g])
    du = np.gradient(u, g)
    assert np.allclose(du[1:-1], f[1:-1], atol=0.02 * fp)
    assert np.max(np.abs(np.diff(u))) < fp * (g[1] - g[0]) * 1.0001


@pytest.mark.parametrize("deg", [90.0, 60.0, 45.0, 20.0, 10.0])
def test_crossed_cylinder_radius_matches_johnson_curvatures(deg):
    th = math.radians(deg)
    for r1, r2 in ((0.3, 0.3), (0.2, 0.5)):
        re = crossed_cylinder_radius(r1, r2, 1.0, 0.0, 0.0, math.cos(th), 0.0, math.sin(th))
        assert dmt_pull_off(W, re) == pytest.approx(dmt_pull_off_crossed(W, r1, r2, th),
                                                     rel=1e-12)


def test_crossed_cylinder_radius_is_held_below_10_degrees():
    for deg in (5.0, 1.0, 0.0):
        th = math.radians(deg)
        re = crossed_cylinder_radius(0.3, 0.3, 2.0, 0.0, 0.0, math.cos(th), 0.0, math.sin(th))
        assert re == pytest.approx(0.3 / SIN_MIN)
    assert crossed_cylinder_radius(0.3, 0.3, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0) == pytest.approx(0.3)


# ---------------------------------------------------------------------------- pull-off
@pytest.mark.parametrize("name", ["contact_adhesion_pull_off_90", "contact_adhesion_pull_off_45"])
def test_pull_off_force_is_dmt_of_crossed_cylinders(name):
    r: CaseResult = verify.run_case(name, quick=True)
    assert r.passed, f"{r.name}: {r.note}"
    # the contact itself carried exactly the pull-off force at g = 0 (sampled)
    assert r.details["peak_contact_tension"] == pytest.approx(r.reference, rel=1e-3)
    # JKR (3/4 of DMT) would be far off: the law is DMT's
    assert abs(r.computed / (0.75 * r.reference) - 1.0) > 0.2


def test_pull_off_does_not_depend_on_the_penalty():
    soft = va._adhesion_run(90.0, quick=True, penalty_scale=0.5)
    stiff = vh.cached(("adhesion", 90.0, True), lambda: va._adhesion_run(90.0, True))
    assert soft["peak_contact_tension"] == pytest.approx(stiff["peak_contact_tension"], rel=1e-3)
    assert soft["peak_support_force"] == pytest.approx(stiff["peak_support_force"], rel=0.01)
    assert soft["contacts_at_end"] == 0 and soft["energy_error"] < 0.01


# ---------------------------------------------------------------------------- stuck
def _rest_and_push(work: float, push: float) -> float:
    """B (a rigid body free in x and y) rests on a fixed A under no normal load except
    the adhesion; a tangential force ``push`` (mN) along A is ramped on. Returns B's
    x displacement (µm) after 0.6 µs."""
    model = su.crossed_pair(gap=0.0, length_b=3.0)
    a = su.fibre_nodes(model, 0)
    b = su.fibre_nodes(model, 1)
    contact = BeamContact(work_of_adhesion=work)
    sim = Simulation(model, CentralDifference(damping=20.0), contact=[contact],
                     constraints=[Fixed(a, name="A"),
                                  RigidBody(b, {"z": 0.0, "rx": 0.0, "ry": 0.0, "rz": 0.0},
                                            name="B")],
                     loads=[PointLoad(b, "x", push / len(b),
                                      history=lambda t: su.smooth(t, 0.1, 0.3))],
                     failure=False, history_every=50)
    sim.run(t_end=0.6)
    return float(sim.histories()["B.ux"][-1])


def test_adhesion_holds_a_fibre_against_sliding_up_to_mu_f_pull():
    """Derjaguin's friction with an adhesive load: the slip limit is μ times the
    repulsive force, which at no external load equals the pull-off force. 0.9 FS·F_pull
    is held (elastic stick only); without adhesion the same push slides B; twice
    FD·F_pull slides it with adhesion too."""
    fp = dmt_pull_off_crossed(W, 0.3, 0.3)
    held = _rest_and_push(W, 0.9 * fp)
    free = _rest_and_push(0.0, 0.9 * fp)
    slides = _rest_and_push(W, 2.0 * 0.7 * fp)
    assert abs(held) < 1e-3
    assert abs(free) > 0.05 and abs(slides) > 0.05


# ---------------------------------------------------------------------------- W = 0
def _dragged(contact: BeamContact) -> Simulation:
    """A fibre dragged across two clamped fibres it presses on (contacts start, slide,
    change elements and end)."""
    from fibredyn.materials import pan_table1

    m = Model()
    mat = pan_table1()
    m.add_fibre(np.array([[0.0, 0.0, 5.0], [12.0, 0.0, 5.0]]), 0.6, mat, element_length=1.0)
    m.add_fibre(np.array([[0.0, 0.0, 8.0], [12.0, 0.0, 8.0]]), 0.6, mat, element_length=1.0)
    m.add_fibre(np.array([[2.0, 0.595, 0.0], [3.0, 0.595, 13.0]]), 0.6, mat, element_length=1.0)
    ends = [int(m.fibre_nodes[f]) for f in range(3)] + \
        [int(m.fibre_nodes[f + 1] - 1) for f in range(3)]
    cons = [Fixed([ends[0], ends[3], ends[1], ends[4]], name="clamp"),
            NodalMotion([ends[2], ends[5]], dofs=0, velocity=5.0, name="drag"),
            Fixed([ends[2], ends[5]], dofs=(1, 2), name="guide")]
    dragged = np.arange(int(m.fibre_nodes[2]) + 1, int(m.fibre_nodes[3]) - 1)
    sim = Simulation(m, CentralDifference(damping=0.05), contact=[contact], constraints=cons,
                     loads=[PointLoad(dragged, 1, -0.002, name="press")], failure=False)
    sim.run(n_steps=1500)
    return sim


@pytest.mark.slow
def test_zero_work_of_adhesion_gives_todays_forces_bit_for_bit():
    ref = _dragged(BeamContact())
    off = _dragged(BeamContact(work_of_adhesion=0.0, adhesion_range=0.1))
    assert off.contact[0].nlist.cutoff == 0.0
    assert ref.contact[0].n_active > 0
    assert np.array_equal(ref.state.x, off.state.x)
    assert np.array_equal(ref.state.f_con, off.state.f_con)
    hr, ho = ref.histories(), off.histories()
    for k in hr:
        assert np.array_equal(hr[k], ho[k]), k
    assert off.contact[0].adhesion_energy == 0.0


def test_adhesion_range_is_in_the_neighbour_list():
    """A pair 0.8 δ_a apart attracts (it is listed and evaluated); 1.2 δ_a apart it
    does not."""
    for frac, attracts in ((0.8, True), (1.2, False)):
        m = su.crossed_pair(gap=frac * 0.01)
        c = BeamContact(work_of_adhesion=W, adhesion_range=0.01)
        f, c = su.contact_forces(m, c)
        assert c.nlist.cutoff == 0.01
        b = su.fibre_nodes(m, 1)
        fy = float(f[b, 1].sum())
        if attracts:
            fp = dmt_pull_off_crossed(W, 0.3, 0.3)
            assert fy == pytest.approx(-(1 - frac) * fp, rel=1e-6)
            assert c.contacts()["gap"][0] > 0 and c.adhesion_energy < 0
        else:
            assert fy == 0.0 and c.n_active == 0


# ---------------------------------------------------------------------------- config
def test_adhesion_comes_from_the_case_configuration_for_deposition_and_test():
    from fibredyn.config import CaseConfig, ConfigError, apply_overrides, default_config_text

    c = CaseConfig()
    assert c.contact.work_of_adhesion_J_per_m2 == 0.0
    assert c.to_tensile_options().contact.beam()["work_of_adhesion"] == 0.0
    c2 = apply_overrides(c, {"contact.work_of_adhesion_J_per_m2": 0.1,
                             "contact.adhesion_range": 0.02})
    for opt in (c2.to_tensile_options(), c2.to_deposition_options()):
        kw = opt.contact.beam()
        assert kw["work_of_adhesion"] == pytest.approx(1e-4) and kw["adhesion_range"] == 0.02
        bc = BeamContact(**kw)
        assert bc.work_of_adhesion == pytest.approx(1e-4)
    text = default_config_text()
    assert "\nwork_of_adhesion_J_per_m2 = 0.0" in text and "\nadhesion_range = " in text
    for key, bad, shown, allowed in (("work_of_adhesion_J_per_m2", -0.1, "-0.1", ">= 0"),
                                     ("adhesion_range", 0.5, "0.5", "<= 0.1"),
                                     ("adhesion_range", 0.0, "0", "> 0")):
        with pytest.raises(ConfigError, match=rf"contact\.{key} = {shown}: .*{allowed}"):
            apply_overrides(c, {f"contact.{key}": bad})
    with pytest.raises(ValueError, match="contact.work_of_adhesion"):
        BeamContact(work_of_adhesion=-1.0)
    with pytest.raises(ValueError, match="contact.adhesion_range"):
        BeamContact(adhesion_range=1.0)


# ---------------------------------------------------------------------------- pipeline
@pytest.mark.slow
def test_smoke_case_runs_with_adhesion_in_deposition_and_test(tmp_path):
    """The whole pipeline (active-set deposition, test, outputs) with W = 0.1 J/m²: it
    finishes, the balance closes, and the adhesive forces (~2e-4 mN per crossing)
    change the network force (~0.4 mN) by far less than 1 %."""
    from fibredyn.case import run_case
    from fibredyn.config import CaseConfig, apply_overrides

    cfg = apply_overrides(CaseConfig.smoke(), {"contact.work_of_adhesion_J_per_m2": 0.1})
    res = run_case(cfg, tmp_path / "adh")
    s = res.summary
    assert s["final_energy_error"] < 0.01
    assert s["n_contacts"] >= 1
    ref = json.loads((Path(__file__).parent / "data" / "regression_smoke.json").read_text())
    assert s["max_force_mN"] == pytest.approx(ref["max_force_mN"], rel=0.01)
