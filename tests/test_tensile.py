"""Tensile test procedure (issue 5): exact initial stiffness, unloaded fibres, cases 1/2."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.analysis import chord_stiffness
from fibredyn.config import CaseConfig
from fibredyn.materials import ElastoPlastic, pan_table1
from fibredyn.network.generate import generate_network
from fibredyn.procedures.frame import split_halves
from fibredyn.procedures.tensile import TensileOptions, tensile_test


def _exact_stiffness(net, E):
    """Σ over bridging fibres of EA/L cos²θ + 12EI/L³ sin²θ (clamped–clamped, mN/µm)."""
    return chord_stiffness(net, [ElastoPlastic.elastic(E)], timoshenko=False)


def test_initial_stiffness_without_contact_is_exact():
    """Straight (undeposited) fibres, contact off: K = Σ_bridging EA/L·cos²θ +
    12EI/L³·sin²θ within 2 % (deposited networks: tests/test_linear_stiffness.py)."""
    net = generate_network(cell=(60.0, 60.0), n_fibres=8, element_length=2.0, seed=11)
    E = 20.77
    k_exact, br = _exact_stiffness(net, E)
    assert br.sum() >= 2
    opt = TensileOptions(contact="none", failure=False, max_strain=0.002, velocity=1.0,
                         ramp_strain=0.0004, damping=0.0, stop_at_failure=False,
                         output_points=200)
    res = tensile_test(net, [ElastoPlastic.elastic(E)], opt, keep_simulation=True)
    c = res.curve
    eps, F = c["strain"], c["force_mN"]
    sel = eps > 0.6 * eps[-1]
    k_num = np.polyfit(eps[sel] * net.cell[0], F[sel], 1)[0]
    assert k_num == pytest.approx(k_exact, rel=0.02)
    # fibres tied to one half only carry no force: exactly none on the clamped half;
    # on the moving half only the inertia of their rigid translation (dynamic, small)
    ax = res.simulation.element_fields()["axial_force"]
    fib = res.model.fibre
    model = res.model
    left, _ = split_halves(model, model.x0, net.cell)
    ends = model.fibre_end_nodes()
    left_only = np.isin(ends, left).all(axis=1)
    right_only = ~np.isin(ends, left).any(axis=1)
    f_bridging = np.abs(ax[br[fib]]).max()
    assert left_only.any() or right_only.any()
    if left_only.any():
        assert np.abs(ax[left_only[fib]]).max() < 1e-12 * f_bridging
    if right_only.any():
        assert np.abs(ax[right_only[fib]]).max() < 0.05 * f_bridging


@pytest.fixture(scope="module")
def small_case2(deposited_40um_6fibres):
    # the stored deposited 6-fibre network (tests/conftest.py)
    dep = deposited_40um_6fibres
    opt = TensileOptions(max_strain=1.6, output_points=300)
    return tensile_test(dep, [pan_table1()], opt)


def test_case2_breaks_and_fails(small_case2):
    res = small_case2
    s = res.summary
    c = res.curve
    assert s["n_breaks"] >= 1
    assert s["max_force_mN"] > 0
    # elastic stage, then hardening: yield well before the peak
    assert s["yield_strain"] is not None and s["yield_strain"] < s["strain_at_max_force"]
    # every abrupt force drop (> 10 % of the peak between curve points) coincides with
    # recorded fibre breaks (seed paper §3)
    F = c["force_mN"]
    drops = np.nonzero(np.diff(F) < -0.1 * s["max_force_mN"])[0]
    assert drops.size >= 1
    for i in drops:
        lo, hi = max(0, i - 3), min(len(F) - 1, i + 4)
        assert c["breaks"][hi] > c["breaks"][lo]
    # quasi-static: kinetic energy small against internal energy
    assert s["max_kinetic_to_internal_energy"] < 0.1
    assert np.all(np.diff(c["breaks"]) >= 0)


def test_case1_no_breaks_large_reorientation():
    net = generate_network(cell=(40.0, 40.0), n_fibres=5, element_length=2.0, seed=4)
    opt = TensileOptions(failure=False, max_strain=0.6, contact="none", output_points=100)
    res = tensile_test(net, [pan_table1()], opt)
    assert res.summary["n_breaks"] == 0
    h = res.curve["hermans"]
    # fibres rotate toward the loading axis
    assert h[-1] > h[0] + 0.1
    assert res.curve["force_mN"][-1] > 0


def test_shear_and_biaxial_run():
    net = generate_network(cell=(30.0, 30.0), n_fibres=5, element_length=2.0, seed=6)
    for load in ("shear", "biaxial"):
        opt = TensileOptions(load=load, failure=False, max_strain=0.05, contact="none",
                             output_points=50)
        res = tensile_test(net, [pan_table1()], opt)
        assert np.isfinite(res.curve["force_mN"]).all()
        assert res.summary["load"] == load
    assert "force_z_mN" in res.curve


def test_bad_options():
    with pytest.raises(ValueError, match="test.load"):
        TensileOptions(load="torsion")
    with pytest.raises(ValueError, match="test.velocity"):
        TensileOptions(velocity=0.0)


def test_case2_break_counts_three_ways_and_grip_breaks(small_case2):
    """Fibre ruptures, eroded elements and distinct break sites as functions of strain
    (issue 16 item 2) and grip breaks (item 5), consistent with each other and with
    the element activity at the end of the run."""
    res = small_case2
    c, s = res.curve, res.summary
    # cumulative counts (break sites are not: two sites of a fibre merge if the
    # elements between them erode too)
    for k in ("breaks", "eroded_elements", "grip_breaks", "eroded_length_um"):
        assert np.all(np.diff(c[k]) >= 0), k
    assert np.all(c["eroded_elements"] >= c["break_sites"])
    assert np.all(c["eroded_elements"] >= c["breaks"])
    assert np.all(c["grip_breaks"] <= c["breaks"])
    assert s["n_break_sites"] >= 1
    assert s["n_eroded_elements"] == c["eroded_elements"][-1] >= s["n_breaks"]
    assert s["n_break_sites"] == c["break_sites"][-1]
    assert s["n_grip_breaks"] == c["grip_breaks"][-1] == sum(b["grip"] for b in res.breaks)
    # every break event's elements are eroded; the events' counts add up
    assert sum(b["n_elements_eroded"] for b in res.breaks) == s["n_eroded_elements"]
    m = res.model
    for b in res.breaks:
        n_el = m.fibre_elems[b["fibre"] + 1] - m.fibre_elems[b["fibre"]]
        assert b["grip"] == (b["element_in_fibre"] in (0, n_el - 1))
    L0 = m.lengths()
    assert L0.min() * s["n_eroded_elements"] <= s["eroded_length_um"] \
        <= L0.max() * s["n_eroded_elements"]
    assert s["eroded_length_per_break_um"] == pytest.approx(
        s["eroded_length_um"] / s["n_breaks"], rel=1e-12)
    fig6 = s["break_counts_at_fig6_strains"]
    assert set(fig6) == {"0.5", "1.15"}
    for row in fig6.values():
        if row is not None:
            assert row["fibre_ruptures"] <= row["eroded_elements"]


def test_break_sites_and_grip_elements():
    from fibredyn.model import Model
    from fibredyn.procedures.frame import break_sites, grip_elements

    m = Model()
    for z in (0.0, 5.0):
        m.add_fibre(np.array([[0.0, 0.0, z], [10.0, 0.0, z]]), 0.6, pan_table1(),
                    element_length=2.0)
    assert m.n_elements == 10
    act = np.ones(10, dtype=bool)
    assert break_sites(m, act) == 0
    act[[1, 2, 4]] = False   # fibre 0: a run of two and a single element
    act[[5]] = False         # fibre 1: its first element (the run does not continue
    assert break_sites(m, act) == 3  # from fibre 0's last element, which is active)
    act[4] = True
    act[[4, 5]] = False      # fibre 0's last and fibre 1's first: two sites, not one
    assert break_sites(m, act) == 3
    g = grip_elements(m, m.fibre_end_nodes().ravel())
    np.testing.assert_array_equal(np.nonzero(g)[0], [0, 4, 5, 9])


def test_a_frame_faster_than_the_studied_speed_warns():
    """The strain rate moves the frame at rate × cell side: above twice the 20 m/s of
    the quasi-static study the test warns and names the rate to use; not at 20 m/s."""
    import warnings

    net = generate_network(cell=(60.0, 60.0), n_fibres=4, element_length=2.0, seed=11)
    opt = TensileOptions(contact="none", failure=False, max_strain=0.0005, ramp_strain=0.0,
                         strain_rate=1.0, output_points=10)       # 60 m/s on 60 µm
    with pytest.warns(UserWarning, match=r"frame moves at 60 m/s.*about 0\.333 /µs"):
        tensile_test(net, [pan_table1()], opt)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tensile_test(net, [pan_table1()], opt.model_copy(update={"strain_rate": 0.3}))


def test_a_biaxial_side_faster_than_the_studied_speed_warns():
    """In a biaxial test every side moves at the same strain rate, so in a cell that is
    not square the longer side moves faster than the main one: the default's 20 m/s
    on the 100 µm side is 60 m/s on the 300 µm side, and the warning names that side."""
    net = generate_network(cell=(100.0, 300.0), n_fibres=8, element_length=4.0, seed=0)
    opt = TensileOptions(contact="none", failure=False, max_strain=0.0005, ramp_strain=0.0,
                         output_points=10, load="biaxial")
    with pytest.warns(UserWarning, match=r"frame moves at 60 m/s \(300 µm cell side\)"
                                         r".*about 0\.0667 /µs"):
        s = tensile_test(net, [pan_table1()], opt).summary
    assert s["velocity_m_per_s"] == 20.0 and s["gauge_length_um"] == 100.0


def test_the_default_frame_speed_in_an_oblique_test():
    """The default speed is the main part's over the gauge length along the direction,
    Lx |cos a| + Lz |sin a|: at 45° in the paper's cell, 20 m/s over 141 µm."""
    net = generate_network(cell=(100.0, 100.0), n_fibres=6, element_length=4.0, seed=11)
    opt = TensileOptions(contact="none", failure=False, max_strain=0.0005, ramp_strain=0.0,
                         output_points=10, direction=45.0)
    s = tensile_test(net, [pan_table1()], opt).summary
    L = 100.0 * 2 * np.cos(np.pi / 4)
    assert s["gauge_length_um"] == pytest.approx(L)
    assert s["velocity_m_per_s"] == 20.0
    assert s["strain_rate_per_us"] == pytest.approx(20.0 / L)


@pytest.mark.parametrize("side, speed", [(60.0, 12.0), (200.0, 20.0)])
def test_the_default_frame_speed_is_the_slower_of_the_study(side, speed):
    """Left at none, the test pulls the frame at the slower of the study's 20 m/s and
    0.2 /µs: 20 m/s from 100 µm on (0.2 /µs exactly on the paper's cell), 0.2 /µs in
    a smaller cell; a rate scales with the cell, a velocity overrides both; the
    summary names both."""
    from fibredyn.procedures.tensile import STUDIED_FRAME_SPEED, STUDIED_STRAIN_RATE, TestConfig

    d = TestConfig()
    assert d.strain_rate is None and d.velocity is None
    assert d.frame_speed(100.0) == 0.2 * 100.0 == STUDIED_FRAME_SPEED
    assert d.frame_speed(1000.0) == STUDIED_FRAME_SPEED
    assert d.frame_speed(40.0) == STUDIED_STRAIN_RATE * 40.0
    assert TestConfig(strain_rate=0.1).frame_speed(300.0) == pytest.approx(30.0)
    assert TestConfig(strain_rate=0.1, velocity=5.0).frame_speed(300.0) == 5.0
    net = generate_network(cell=(side, side), n_fibres=4, element_length=4.0, seed=11)
    opt = TensileOptions(contact="none", failure=False, max_strain=0.0005, ramp_strain=0.0,
                         output_points=10)
    s = tensile_test(net, [pan_table1()], opt).summary
    assert s["velocity_m_per_s"] == pytest.approx(speed)
    assert s["strain_rate_per_us"] == pytest.approx(speed / side)


def test_the_default_is_the_earlier_rate_to_the_bit_in_the_paper_cell():
    """In the paper's 100 µm cell the default test (20 m/s) is the earlier default
    (0.2 /µs) step for step: the same curve to the bit."""
    net = generate_network(cell=(100.0, 100.0), n_fibres=5, element_length=4.0, seed=3)
    opt = TensileOptions(contact="none", failure=False, max_strain=0.01, output_points=10)
    a = tensile_test(net, [pan_table1()], opt)
    b = tensile_test(net, [pan_table1()], opt.model_copy(update={"strain_rate": 0.2}))
    assert a.summary["n_steps"] == b.summary["n_steps"] > 0
    for k in ("strain", "force_mN"):
        np.testing.assert_array_equal(a.curve[k], b.curve[k])


def test_the_large_cell_study_file_is_the_documented_study():
    """examples/quasistatic_study_cell300.toml (docs/performance.md, "In a larger cell")
    resolves to 90 fibres at the default density in a 300 µm cell, three seeds, every
    deposition setting at its default, and frames at 5, 20, 15 and 60 m/s."""
    from pathlib import Path

    from fibredyn.procedures.deposit import DepositionConfig
    from fibredyn.study import load_study

    f = Path(__file__).resolve().parents[1] / "examples" / "quasistatic_study_cell300.toml"
    runs = list(load_study(f).runs())
    assert sorted({r.seed for r in runs}) == [0, 1, 2] and len(runs) == 12
    speeds = set()
    for r in runs:
        c = r.config
        assert c.network.cell == [300.0, 300.0] and c.network.n_fibres == 90
        n0, (lx0, lz0) = CaseConfig().network.n_fibres, CaseConfig().network.cell
        assert c.network.n_fibres / 300.0**2 == pytest.approx(n0 / (lx0 * lz0))  # default
        assert c.deposition == DepositionConfig()
        speeds.add(round(c.test.frame_speed(300.0), 6))
    assert speeds == {5.0, 20.0, 15.0, 60.0}
