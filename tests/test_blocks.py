"""Compiled blocks of steps (issue 14 item 3): :meth:`Simulation.run` advances many steps
per compiled call when every part of the simulation can be stepped in compiled code.
The blocks give the same bits as the step-by-step Python path, sample the histories
and the sampled outputs at the same steps, keep the guard and let Ctrl-C through."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from fibredyn import solver
from fibredyn.errors import InstabilityError

_spec = importlib.util.spec_from_file_location(
    "stepping_reference", Path(__file__).parent / "data" / "stepping_reference.py")
assert _spec is not None and _spec.loader is not None
scen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scen)


class _Sampled:
    """A sampled output (every_step = False) that notes the steps it sees."""

    every_step = False

    def __init__(self) -> None:
        self.steps: list[int] = []

    def maybe_record(self, sim, force: bool = False) -> None:
        self.steps.append(sim.state.step)


def _tensile(compiled: bool, n_steps: int = 2500):
    """The reference tensile scenario (rigid bodies, a displacement callable, contact,
    plasticity, erosion) with a sampled output."""
    from fibredyn import BeamContact, RigidBody, Simulation
    from fibredyn.materials import ElastoPlastic
    from fibredyn.solver import CentralDifference

    mat = ElastoPlastic("weak", 20.77, yield_stress=0.1,
                        hardening_table=[(0.0, 0.1), (1.0, 0.2)], failure_strain=0.08)
    model = scen._model(mat)
    ends = model.fibre_end_nodes().ravel()
    right = model.x0[ends, 0] >= 0.5 * scen.CELL

    def u(t: float) -> float:
        return 10.0 * t * t / 2.0 if t < 1.0 else 10.0 * (t - 0.5)

    cons = [RigidBody.clamped(ends[~right], name="left"),
            RigidBody(ends[right], prescribed={d: 0.0 for d in range(1, 6)},
                      displacement={0: u}, name="right")]
    out = _Sampled()
    sim = Simulation(model, CentralDifference(safety=0.8), contact=[BeamContact()],
                     constraints=cons, history_every=25, outputs=[out])
    sim.compiled_blocks = compiled
    sim.run(n_steps=n_steps)
    return sim, out


def test_blocks_give_the_same_bits_as_python_steps():
    a, out_a = _tensile(True)
    b, out_b = _tensile(False)
    assert a.timings["compiled_steps"] > 0.9 * a.state.step  # the blocks did run
    assert b.timings["compiled_steps"] == 0
    assert a.breaks == b.breaks and len(a.breaks) > 0
    ha, hb = a.histories(), b.histories()
    assert sorted(ha) == sorted(hb)
    for k in ha:
        assert np.array_equal(ha[k], hb[k]), k
    for k in ("x", "v", "R", "w", "f_int", "f_con", "react"):
        assert np.array_equal(getattr(a.state, k), getattr(b.state, k)), k
    assert a.state.energy == b.state.energy
    assert a.contact[0].max_penetration_seen == b.contact[0].max_penetration_seen
    assert a.contact[0].worst_penetration == b.contact[0].worst_penetration
    assert np.array_equal(a.contact[0].contacts()["fn"], b.contact[0].contacts()["fn"])
    # the sampled output saw every history sample (and, step by step, every step)
    assert set(range(0, a.state.step + 1, 25)) <= set(out_a.steps)
    assert out_b.steps == list(range(a.state.step + 1))


def test_checkpoint_taken_between_blocks_continues_exactly():
    a, _ = _tensile(True, 2500)
    b, _ = _tensile(True, 1000)
    arr, meta = b.get_checkpoint()
    c, _ = _tensile(True, 0)
    c.restore_checkpoint({k: np.array(v) for k, v in arr.items()}, meta)
    c.run(n_steps=1500)
    assert c.state.step == a.state.step
    assert np.array_equal(c.state.x, a.state.x)
    assert np.array_equal(c.histories()["right.fx"], a.histories()["right.fx"])


def test_ctrl_c_is_checked_during_blocks(monkeypatch):
    calls = []
    monkeypatch.setattr(solver._interrupt, "check", lambda: calls.append(1))
    sim, _ = _tensile(True, 1000)
    assert sim.timings["compiled_steps"] > 0
    assert len(calls) >= 1000 // solver.BLOCK_STEPS


def test_an_output_without_a_declaration_sees_every_step():
    from fibredyn import Model, Simulation
    from fibredyn.materials import ElastoPlastic

    class Every:
        def __init__(self) -> None:
            self.steps: list[int] = []

        def maybe_record(self, sim, force: bool = False) -> None:
            self.steps.append(sim.state.step)

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(20.77), element_length=2.0)
    out = Every()
    sim = Simulation(m, failure=False, outputs=[out])
    sim.state.v[:, 1] = np.linspace(0.0, 0.01, m.n_nodes)
    sim.run(n_steps=300)
    assert sim.timings["compiled_steps"] == 0
    assert out.steps == list(range(301))


@pytest.mark.parametrize("compiled", [True, False])
def test_guard_stops_a_block_with_a_diagnosis(compiled):
    """A runaway (kinetic energy above runaway_factor × the energy put in) stops at the
    first guarded step, in a block as step by step."""
    from fibredyn import Model, Simulation
    from fibredyn.materials import ElastoPlastic

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(20.77), element_length=2.0)
    out = _Sampled()
    sim = Simulation(m, failure=False, outputs=[out], runaway_factor=0.5)
    sim.compiled_blocks = compiled
    sim.state.v[:, 1] = 0.01
    with pytest.raises(InstabilityError) as err:
        sim.run(n_steps=300)
    assert err.value.diagnosis["step"] == 10
    assert sim.histories()["step"][-1] == 10


def test_parts_without_their_protocol_are_rejected():
    from fibredyn import Model, Simulation
    from fibredyn.materials import ElastoPlastic

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(20.77), element_length=2.0)
    with pytest.raises(TypeError, match="contact: object is no force provider"):
        Simulation(m, contact=[object()])
    with pytest.raises(TypeError, match="outputs: object is no output"):
        Simulation(m, outputs=[object()])
    assert isinstance(_Sampled(), solver.SampledOutput)


def test_plane_loads_and_releases_run_in_blocks(monkeypatch):
    """The reference deposition-like run (nodal motions with displacement callables, a
    release by ``until``, point loads with a history, contact then a frictional plane)
    runs in compiled blocks; tests/test_stepping_reference.py compares its bits with
    the stored run of the Python step."""
    counts = []
    orig = scen._pack

    def pack(sim):
        counts.append((sim.timings["compiled_steps"], sim.state.step))
        return orig(sim)

    monkeypatch.setattr(scen, "_pack", pack)
    scen.deposition()
    compiled, steps = counts[0]
    assert steps == 2000 and compiled > 0.9 * steps



def _watched(compiled: bool, listed: bool = False):
    from fibredyn import Model, NodalMotion, Simulation
    from fibredyn.materials import ElastoPlastic
    from fibredyn.nodal_forces import ConstantForces

    class Watch:
        every_step = False

        def __init__(self) -> None:
            self.first: int | None = None
            self.calls = 0

        def maybe_record(self, sim, force: bool = False) -> None:
            self.calls += 1
            if self.first is None and sim.state.react[0, 1] < -1e-4:
                self.first = sim.state.step

        def watched_reactions(self, sim):
            if self.first is not None:
                return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
            if listed:  # the sources as a plain list (WATCH_REACTION)
                return np.array([0]), np.array([1]), np.array([-1e-4]), [0]
            return np.array([0]), np.array([1]), np.array([-1e-4])

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                ElastoPlastic.elastic(20.77), element_length=2.0)
    out = Watch()
    # pulled up: the held node's reaction points down
    pull = ConstantForces(np.arange(1, m.n_nodes), 1, np.full(m.n_nodes - 1, 1e-4))
    sim = Simulation(m, failure=False, contact=[pull], outputs=[out], history_every=10**9,
                     constraints=[NodalMotion([0], "all")])
    assert isinstance(out, solver.WatchedOutput)
    sim.compiled_blocks = compiled
    sim.run(n_steps=600)
    return sim, out


def test_watched_reaction_ends_a_block_at_its_step():
    """A WatchedOutput is called after the first step at which its reaction passes the
    bound (a block ends there), in blocks as step by step; constant nodal forces run in
    the blocks with the same bits."""
    a, out_a = _watched(True)
    b, out_b = _watched(False)
    assert out_b.first is not None and 1 < out_b.first < 600
    assert out_a.first == out_b.first
    assert a.timings["compiled_steps"] > 500 and out_a.calls < 20
    assert b.timings["compiled_steps"] == 0 and out_b.calls == 601
    for k in ("x", "v", "react", "f_con"):
        assert np.array_equal(getattr(a.state, k), getattr(b.state, k)), k
    assert a.state.energy == b.state.energy
    c, out_c = _watched(True, listed=True)  # sources as a list: the same run
    assert out_c.first == out_b.first
    assert np.array_equal(c.state.x, b.state.x)
