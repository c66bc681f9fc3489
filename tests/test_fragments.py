"""Free fragments (issue 16 item 4): detection, the drag that brings them to rest and
their deletion."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.bc import RigidBody
from fibredyn.materials import pan_table1
from fibredyn.model import Model
from fibredyn.procedures.fragments import FragmentDelete, FragmentDrag, free_nodes
from fibredyn.solver import CentralDifference, Simulation


def _two_fibres():
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 0.6, pan_table1(),
                element_length=2.0)
    m.add_fibre(np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0]]), 0.6, pan_table1(),
                element_length=2.0)
    return m


def test_free_nodes():
    m = _two_fibres()
    tied = m.fibre_end_nodes().ravel()
    act = np.ones(m.n_elements, dtype=bool)
    assert not free_nodes(m, act, tied).any()
    act[[1, 3]] = False  # fibre 0 broken twice: nodes 2 and 3 form a free piece
    np.testing.assert_array_equal(np.nonzero(free_nodes(m, act, tied))[0], [2, 3])
    act[2] = False  # the piece's only element erodes too: its nodes stay free
    np.testing.assert_array_equal(np.nonzero(free_nodes(m, act, tied))[0], [2, 3])


def test_drag_stops_a_free_fibre_and_books_its_energy():
    """A fibre tied to nothing, thrown at 1 m/s, slows as e^{−αt}; the drag's work is
    the kinetic energy lost and the solver's energy balance holds. The tied fibre next
    to it gets no drag."""
    m = _two_fibres()
    held = np.arange(m.fibre_nodes[1], m.fibre_nodes[2])
    alpha = 2.0
    drag = FragmentDrag(m, held, alpha)
    sim = Simulation(m, CentralDifference(safety=0.5), contact=[drag],
                     constraints=[RigidBody.clamped(held, name="frame")], failure=False)
    free = np.arange(m.fibre_nodes[0], m.fibre_nodes[1])
    sim.state.v[free, 0] = 1.0
    ke0 = 0.5 * float(np.sum(sim.m[free])) * 1.0
    sim.run(t_end=1.0)
    v = sim.state.v[free, 0]
    assert drag.n_free_nodes == free.size
    np.testing.assert_allclose(v, np.exp(-alpha * sim.state.t), rtol=2e-3)
    ke = sim.state.energy["kinetic"]
    assert drag.work == pytest.approx(ke0 - ke, rel=2e-3)
    assert sim.energy_error() < 2e-3


def test_bad_drag():
    with pytest.raises(ValueError, match="fragment_drag"):
        FragmentDrag(_two_fibres(), np.array([0]), 0.0)


def test_delete_removes_a_fragment_and_books_its_energy():
    """Fibre 0 broken at elements 2 and 7 (its ends clamped): elements 3–6 are a free
    piece, thrown at 1 m/s. Deletion erodes exactly them the first step, stops their
    nodes, books their kinetic energy as its work and keeps the energy balance; the
    parts still tied (elements 0–1, 8–9) and the other fibre are untouched."""
    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]), 0.6, pan_table1(),
                element_length=2.0)
    m.add_fibre(np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0]]), 0.6, pan_table1(),
                element_length=2.0)
    f0 = np.arange(m.fibre_nodes[0], m.fibre_nodes[1])
    held = np.concatenate([f0[[0, -1]], np.arange(m.fibre_nodes[1], m.fibre_nodes[2])])
    dele = FragmentDelete(m, held)
    sim = Simulation(m, CentralDifference(safety=0.5), contact=[dele],
                     constraints=[RigidBody.clamped(held, name="frame")], failure=False)
    act = sim.state.es["active"]
    act[[2, 7]] = False
    piece = f0[3:8]  # nodes of elements 3..6
    sim.state.v[piece, 1] = 1.0
    ke0 = 0.5 * float(np.sum(sim.m[piece]))
    x_before = sim.state.x[piece].copy()
    sim.run(n_steps=50)
    expect = np.zeros(m.n_elements, dtype=bool)
    expect[3:7] = True
    np.testing.assert_array_equal(dele.deleted, expect)
    np.testing.assert_array_equal(act, ~(expect | np.isin(np.arange(m.n_elements), [2, 7])))
    assert np.all(sim.state.v[piece] == 0.0) and np.all(sim.state.w[piece] == 0.0)
    # stopped after one step: moved by at most one step's travel
    assert np.max(np.abs(sim.state.x[piece] - x_before)) <= 1.0 * sim.dt * 1.0001
    assert dele.work == pytest.approx(ke0, rel=1e-9)
    assert len(dele.events) == 1
    ev = dele.events[0]
    assert ev["fibre"] == 0 and ev["n_elements"] == 4
    assert ev["length_um"] == pytest.approx(8.0, rel=1e-9)
    assert sim.energy_error() < 1e-6
    # nothing more to delete: the work stays
    sim.run(n_steps=20)
    assert dele.work == pytest.approx(ke0, rel=1e-9)


def test_deleted_elements_are_charged_to_the_break_that_freed_them():
    d = FragmentDelete(_two_fibres(), np.array([0]))
    d.events = [{"time_us": 2.0, "fibre": 0, "n_elements": 3},
                {"time_us": 5.0, "fibre": 0, "n_elements": 2},
                {"time_us": 5.0, "fibre": 1, "n_elements": 4}]
    breaks = [{"time": 1.0, "fibre": 0}, {"time": 2.0, "fibre": 0},
              {"time": 4.0, "fibre": 1}, {"time": 4.5, "fibre": 0}]
    assert d.deleted_per_break(breaks) == [0, 3, 4, 2]


@pytest.mark.slow
def test_delete_in_a_tensile_test(deposited_40um_6fibres):
    """Case 2 on a deposited 6-fibre network with deletion: the same curve as with free
    fragments up to the first deletion; deleted elements never count as eroded (the
    break events add up to the eroded elements); the energy balance holds."""
    from fibredyn.procedures.tensile import TensileOptions, tensile_test

    dep = deposited_40um_6fibres
    res = {}
    for mode in ("free", "delete"):
        opt = TensileOptions(max_strain=1.6, output_points=300, fragments=mode)
        res[mode] = tensile_test(dep, [pan_table1()], opt)
    d, f = res["delete"], res["free"]
    c, s = d.curve, d.summary
    assert s["n_deleted_elements"] > 0, "this network makes no fragment: pick another"
    assert s["n_deleted_elements"] == c["deleted_elements"][-1]
    first = int(np.nonzero(c["deleted_elements"] > 0)[0][0])
    n = min(first, f.curve["force_mN"].size)
    np.testing.assert_allclose(c["force_mN"][:n], f.curve["force_mN"][:n], rtol=1e-12,
                               atol=1e-15)
    assert sum(b["n_elements_eroded"] for b in d.breaks) == s["n_eroded_elements"]
    assert sum(b["n_elements_deleted"] for b in d.breaks) == s["n_deleted_elements"]
    assert s["fragment_deleted_work_nJ"] == c["fragment_deleted_work_nJ"][-1] >= 0.0
    assert np.max(c["energy_error"]) < 0.02


def test_config_offers_delete_and_names_the_choices():
    from fibredyn.config import config_from_dict
    from fibredyn.errors import ConfigError

    cfg = config_from_dict({"test": {"fragments": "delete"}})
    assert cfg.to_tensile_options().fragments == "delete"
    assert config_from_dict({}).to_tensile_options().fragments == "free"  # the default
    with pytest.raises(ConfigError) as e:
        config_from_dict({"test": {"fragments": "vanish"}})
    msg = str(e.value)
    assert "fragments" in msg and "vanish" in msg and "delete" in msg and "damp" in msg
