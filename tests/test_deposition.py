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
