"""Tensile test procedure (issue 5): exact initial stiffness, unloaded fibres, cases 1/2."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.materials import ElastoPlastic, pan_table1
from fibredyn.model import Model
from fibredyn.network.generate import generate_network
from fibredyn.procedures.frame import bridging_fibres, split_halves
from fibredyn.procedures.tensile import TensileOptions, tensile_test


def _exact_stiffness(net, E):
    """Σ over bridging fibres of EA/L cos²θ + 12EI/L³ sin²θ (clamped–clamped, mN/µm)."""
    model = Model.from_network(net, [ElastoPlastic.elastic(E)])
    left, right = split_halves(model, model.x0, net.cell)
    br = bridging_fibres(model, left, right)
    k = 0.0
    for f in np.nonzero(br)[0]:
        p = net.fibre_points(f)
        d = p[-1] - p[0]
        L = np.linalg.norm(d)
        c2 = (d[0] / L) ** 2
        r = 0.5 * net.diameter[f]
        A, I = np.pi * r**2, np.pi * r**4 / 4
        k += E * A / L * c2 + 12 * E * I / L**3 * (1 - c2)
    return k, br


def test_initial_stiffness_without_contact_is_exact():
    """With contact off, K = Σ_bridging EA/L·cos²θ + 12EI/L³·sin²θ within 2 %."""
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
def small_case2():
    from fibredyn.procedures.deposit import DepositionOptions, deposit
    net = generate_network(cell=(40.0, 40.0), n_fibres=6, element_length=2.0, seed=2)
    dep = deposit(net, [pan_table1()], DepositionOptions(velocity=10.0,
                                                          settle_time=0.3, final_settle_time=1.0))
    opt = TensileOptions(max_strain=1.6, output_points=300)
    return tensile_test(dep.network, [pan_table1()], opt)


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
