"""Thread policy (fibredyn.threads): precedence, validation, restoring the count, and
the same bits for any thread count."""

from __future__ import annotations

import time

import numba
import numpy as np
import pytest

from fibredyn import threads
from fibredyn.bc import Fixed, PointLoad
from fibredyn.contact.beam_contact import BeamContact
from fibredyn.materials import pan_table1
from fibredyn.model import Model
from fibredyn.solver import CentralDifference, Simulation


@pytest.fixture(autouse=True)
def _clean(monkeypatch):
    monkeypatch.delenv(threads.ENV_VAR, raising=False)
    threads.set_threads(None)
    old = numba.get_num_threads()
    yield
    threads.set_threads(None)
    numba.set_num_threads(old)


def test_precedence_argument_setting_environment(monkeypatch):
    top = threads.max_threads()
    monkeypatch.setenv(threads.ENV_VAR, "1")
    assert threads.get_threads() == 1
    assert threads.choose_threads(10**6) == 1
    threads.set_threads(2)
    assert threads.choose_threads(10) == min(2, top)  # setting beats the environment
    assert threads.choose_threads(10, 1) == 1  # an argument beats both
    threads.set_threads("auto")
    monkeypatch.setenv(threads.ENV_VAR, "auto")
    assert threads.is_automatic()
    assert threads.choose_threads(10) == 1  # small model: serial
    assert threads.choose_threads(10, 64) == top  # capped at the pool


@pytest.mark.parametrize("bad", [0, -1, 1.5, "two", True])
def test_bad_counts_are_named(bad):
    with pytest.raises(ValueError, match="threads"):
        threads.set_threads(bad)
    with pytest.raises(ValueError, match="threads"):
        threads.choose_threads(10, bad)


def test_bad_environment_is_named(monkeypatch):
    monkeypatch.setenv(threads.ENV_VAR, "many")
    with pytest.raises(ValueError, match=threads.ENV_VAR):
        threads.get_threads()


def test_automatic_count_within_the_machine():
    n = threads.auto_threads(10**6)
    assert 1 <= n <= threads.max_threads()
    assert threads.auto_threads(threads.PARALLEL_MIN_ELEMENTS - 1) == 1
    assert threads.busy_cores() >= 0


def test_busy_cores_reuses_a_recent_reading(monkeypatch):
    """A reading younger than BUSY_MAX_AGE_S is given again without sampling (a
    deposition asks at every sub-model build); max_age_s=0 reads anew."""
    calls = []

    def read(samples, gap_s):
        calls.append(1)
        return len(calls)

    monkeypatch.setattr(threads, "_read_busy_cores", read)
    monkeypatch.setattr(threads, "_busy_last", None)
    assert threads.busy_cores() == 1
    assert threads.busy_cores() == 1 and len(calls) == 1  # reused
    assert threads.busy_cores(max_age_s=0) == 2  # read anew, and kept
    assert threads.busy_cores() == 2 and len(calls) == 2
    monkeypatch.setattr(threads, "BUSY_MAX_AGE_S", 0.0)
    assert threads.busy_cores() == 3  # no reuse at all


def _mat_sim(n_threads):
    """Two crossed layers of fibres pressed together: beam chunks and contact."""
    m = Model()
    for k in range(12):
        s = np.linspace(0.0, 24.0, 13)
        c = 2.0 * k
        if k % 2:
            pts = np.stack([s, np.full_like(s, 0.0), np.full_like(s, c)], 1)
        else:
            pts = np.stack([np.full_like(s, c), np.full_like(s, 0.55), s], 1)
        m.add_fibre(pts, 0.6, pan_table1(), element_length=1.0)
    fn = m.fibre_nodes
    bottom = np.concatenate([np.arange(fn[f], fn[f + 1]) for f in range(1, 12, 2)])
    top_ends = m.fibre_end_nodes()[0::2].ravel()
    top = np.concatenate([np.arange(fn[f] + 1, fn[f + 1] - 1) for f in range(0, 12, 2)])
    return Simulation(m, CentralDifference(damping=0.05), contact=[BeamContact()],
                      failure=False, constraints=[Fixed(bottom), Fixed(top_ends, "x", name="ends")],
                      loads=[PointLoad(top, 1, -0.002, name="press")], threads=n_threads,
                      history_every=10)


def test_same_bits_on_one_and_two_threads():
    if threads.max_threads() < 2:
        pytest.skip("needs 2 Numba threads")
    out = []
    for n in (1, 2):
        sim = _mat_sim(n)
        assert sim.beams.n_chunks > 1  # the chunked (parallel) beam kernel
        before = numba.get_num_threads()
        sim.run(n_steps=250)
        assert numba.get_num_threads() == before  # restored
        assert sim.timings["threads"] == n
        assert sim.contact[0].n_active > 0
        out.append(sim)
    a, b = out
    assert np.array_equal(a.state.x, b.state.x)
    assert a.state.energy == b.state.energy
    ha, hb = a.histories(), b.histories()
    assert all(np.array_equal(ha[k], hb[k]) for k in ha)


def test_tuner_keeps_the_fastest_count(monkeypatch):
    monkeypatch.setattr(threads, "max_threads", lambda: 2)
    threads._last_choice.clear()
    tuner = threads.ThreadTuner(10**5, 2)
    assert tuner.candidates == [1, 2]
    cost = {1: 2e-3, 2: 1e-3}  # two threads twice as fast
    for _ in range(4):  # the start: both counts timed twice, alternately
        n, steps = tuner.next_block()
        tuner.record(n, steps, steps * cost[n])
    assert tuner.current == 2
    assert threads._last_choice[tuner.key][0] == 2
    # the machine gets busy: two threads slow down; at the next check one thread wins
    cost = {1: 2e-3, 2: 5e-3}
    n, steps = tuner.next_block()
    assert n == 2 and steps >= 10
    tuner.record(n, steps, steps * cost[n])
    assert tuner.current == 2  # not timed again before RECHECK_S
    tuner._next_check = 0.0
    n, steps = tuner.next_block()
    assert n == 1
    tuner.record(n, steps, steps * cost[n])
    assert tuner.current == 1
    small = threads.ThreadTuner(threads.TUNE_MIN_ELEMENTS - 1)
    assert small.candidates == [1] and small.next_block()[0] == 1


def test_new_tuner_reuses_a_recent_timing_of_its_size(monkeypatch):
    """The deposition builds many short simulations of similar size: a tuner made within
    RECHECK_S of a timing of its size class keeps that winner without timing again; an
    older timing is only its first guess."""
    monkeypatch.setattr(threads, "max_threads", lambda: 2)
    threads._last_choice.clear()
    first = threads.ThreadTuner(3000, 2)
    cost = {1: 1e-3, 2: 2e-3}  # one thread wins
    while first._queue:
        n, steps = first.next_block()
        first.record(n, steps, steps * cost[n])
    assert first.current == 1
    again = threads.ThreadTuner(3500, 2)  # the same size class (2^11 .. 2^12)
    assert again.key == first.key
    assert again._queue == [] and again.current == 1
    n, steps = again.next_block()
    assert n == 1 and steps == 10  # no probe of two threads
    assert again._next_check == pytest.approx(threads._last_choice[first.key][1]
                                              + threads.RECHECK_S)
    threads._last_choice[first.key] = (1, time.perf_counter() - 2 * threads.RECHECK_S)
    old = threads.ThreadTuner(3500, 2)
    assert old.current == 1 and old._queue == [1, 2, 1, 2]  # timed again
    other = threads.ThreadTuner(9000, 2)  # another size class: its own timing
    assert other._queue
    # a winner taken over just before its timing expires: the recheck times it as well
    threads._last_choice[first.key] = (1, time.perf_counter() - threads.RECHECK_S + 0.05)
    late = threads.ThreadTuner(3500, 2)
    assert late._queue == []
    time.sleep(0.06)
    seen = []
    for _ in range(3):
        n, steps = late.next_block()
        seen.append(n)
        late.record(n, steps, steps * cost[n])
    assert seen == [1, 2, 1] and late.current == 1


def test_automatic_run_switching_threads_gives_the_same_bits(monkeypatch):
    """A tuned run (switching between counts in mid-run) against a one-thread run."""
    if threads.max_threads() < 2:
        pytest.skip("needs 2 Numba threads")
    monkeypatch.setattr(threads, "PROBE_S", 1e-4)  # blocks of 10 steps: many switches
    monkeypatch.setattr(threads, "TUNE_MIN_ELEMENTS", 64)  # the small mat is timed too
    # both cores count as free: the tuner times 2 threads even while other tests (the
    # other xdist worker, a picture process) keep a core busy
    monkeypatch.setattr(threads, "busy_cores", lambda *a, **k: 0)
    # and the whole pool is allowed (an earlier test in this process may have left a
    # lower count; _clean restores it)
    numba.set_num_threads(threads.max_threads())
    threads._last_choice.clear()  # no recent timing of this size to reuse
    a = _mat_sim(1)
    a.run(n_steps=250)
    b = _mat_sim(None)
    b.run(n_steps=250)
    used = b.timings["steps_per_thread_count"]
    assert set(used) == {1, 2} and sum(used.values()) == 250
    assert np.array_equal(a.state.x, b.state.x)
    assert a.state.energy == b.state.energy


def test_automatic_run_keeps_a_callers_limit(monkeypatch):
    """A caller that set one Numba thread (a worker of a parallel study) gets one."""
    monkeypatch.setattr(threads, "PROBE_S", 1e-4)
    numba.set_num_threads(1)
    sim = _mat_sim(None)
    sim.run(n_steps=60)
    assert set(sim.timings["steps_per_thread_count"]) == {1}
    assert numba.get_num_threads() == 1
