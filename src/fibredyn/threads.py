"""How many Numba threads a run uses: serial for small models, and never more threads
than the machine has free cores.

Every step of a run launches several parallel regions (beam forces, contact passes,
neighbour-list updates). On a model of a few thousand elements a region lasts tens of
microseconds, so the hand-off to a second thread costs more than it saves, and on a
busy machine a region waits at its barrier for a thread the operating system has given
to another program (measured on the paper's case 2: 202–505 s on two threads of a
loaded 2-core laptop, 22.9 s on one). The results are bit-identical for any thread
count (the kernels sum in a fixed order), so the choice only changes the speed.

The choice, in order of precedence:

1. a ``threads`` argument (of :class:`fibredyn.Simulation`, its ``run``, or the
   procedures that pass it on);
2. the process-wide setting of :func:`set_threads` (the CLI's ``--threads N``);
3. the environment variable ``FIBREDYN_THREADS`` (an integer ≥ 1, or ``auto``);
4. automatic: a run of a model below :data:`TUNE_MIN_ELEMENTS` elements uses one
   thread; a larger one is timed (:class:`ThreadTuner`): blocks of steps on one thread
   and on the cores not busy with other programs (and on all cores) are run alternately
   at the start, the fastest count is kept, and the others are timed again every
   :data:`RECHECK_S` seconds, so a run follows the load of the machine. Before the
   first timing the guess is :func:`auto_threads` (one thread below
   :data:`PARALLEL_MIN_ELEMENTS` elements, else the free cores).

``NUMBA_NUM_THREADS`` (read by Numba at import) caps every choice: it is the size of
Numba's thread pool. The automatic choice is also capped by the Numba thread count in
effect when the run starts (``numba.set_num_threads`` of a caller, e.g. one thread per
worker of a parallel study). Example::

    import fibredyn.threads
    fibredyn.threads.set_threads(1)        # every later run on one thread
    fibredyn.threads.set_threads(None)     # back to automatic

    with fibredyn.threads.use_threads(2):  # a block of code on two threads
        ...
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator
from typing import Any

#: environment variable naming a fixed thread count (or "auto")
ENV_VAR = "FIBREDYN_THREADS"

#: models with fewer elements run on one thread (measured with bench/bench_threads.py,
#: docs/performance.md "Threads": below this size two threads gained nothing on an idle
#: 2-core machine, and lost up to several times on a busy one)
PARALLEL_MIN_ELEMENTS = 4000

#: smaller models always run on one thread, untimed (the verification models, single
#: fibres, the paper's case 2, most deposition sub-models below 100 fibres): on the
#: 2-core VM one thread was faster at 452 elements idle (2.45 against 2.09 M
#: element-steps/s) and with a competing program (2.22 against 1.60), two threads only
#: from ≈ 4 700 elements on an idle machine (docs/performance.md "Threads"); the probe
#: blocks of two threads cost case 2 23–24 s against 17.8 s on one thread at load 3
#: (2026-12-23). Was 256.
TUNE_MIN_ELEMENTS = 1024

#: a tuned run times the other thread counts again this often (wall seconds)
RECHECK_S = 5.0

#: wall time of one timed block of steps (s)
PROBE_S = 0.1

_setting: int | None = None


def _parse(value: object, where: str) -> int | None:
    """``None``/"auto" → None (automatic); an integer ≥ 1 → that count."""
    if value is None:
        return None
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("", "auto"):
            return None
        try:
            n = int(v)
        except ValueError:
            raise ValueError(f"{where} = {value!r}: allowed an integer >= 1 or 'auto'") from None
    elif isinstance(value, bool):
        raise ValueError(f"{where} = {value!r}: allowed an integer >= 1 or 'auto'")
    else:
        try:
            n = int(value)  # type: ignore[call-overload]
        except (TypeError, ValueError):
            raise ValueError(f"{where} = {value!r}: allowed an integer >= 1 or 'auto'") from None
        if n != value:
            raise ValueError(f"{where} = {value!r}: allowed an integer >= 1 or 'auto'")
    if n < 1:
        raise ValueError(f"{where} = {value!r}: allowed an integer >= 1 or 'auto'")
    return n


def max_threads() -> int:
    """The size of Numba's thread pool (``NUMBA_NUM_THREADS``, default: the CPU count)."""
    import numba

    # numba.config sets its NUMBA_* attributes at run time (invisible to type checkers)
    config: Any = numba.config
    return int(config.NUMBA_NUM_THREADS)


def set_threads(n: int | str | None) -> None:
    """Set the thread count of every later run in this process: an integer ≥ 1 (capped
    at :func:`max_threads`), or ``None``/``"auto"`` for the automatic choice. An explicit
    count also applies at once to Numba work outside simulations (network generation,
    contact counts). This is what ``--threads N`` of the CLI calls."""
    global _setting
    _setting = _parse(n, "threads")
    if _setting is not None:
        import numba

        numba.set_num_threads(min(_setting, max_threads()))


def get_threads() -> int | None:
    """The requested count that applies when no ``threads`` argument is given
    (:func:`set_threads`, else ``FIBREDYN_THREADS``); ``None`` = automatic."""
    if _setting is not None:
        return _setting
    return _parse(os.environ.get(ENV_VAR), ENV_VAR)


def _own_running_threads() -> int:
    """Threads of this process that are running or runnable now (Linux)."""
    n = 0
    try:
        for tid in os.listdir("/proc/self/task"):
            try:
                with open(f"/proc/self/task/{tid}/stat", "rb") as fh:
                    st = fh.read()
            except OSError:
                continue
            # the state follows the parenthesised command name
            if st[st.rfind(b")") + 2:st.rfind(b")") + 3] == b"R":
                n += 1
    except OSError:
        return 1
    return max(n, 1)


#: a reading of :func:`busy_cores` younger than this (s) is given again without new
#: samples: the deposition builds a new sub-model simulation every few hundred steps
#: and each one's thread tuner asked anew (883 readings of ≈ 5 ms, 4.3 s of the 70 s
#: of the 100-fibre deposition, cProfile, docs/performance.md); the tuner times the
#: counts again every RECHECK_S anyway
BUSY_MAX_AGE_S = 1.0

#: the last reading: (time.monotonic() s, busy cores)
_busy_last: tuple[float, int] | None = None


def busy_cores(samples: int = 3, gap_s: float = 0.002,
               max_age_s: float | None = None) -> int:
    """Cores busy with *other* programs: the kernel's count of runnable tasks
    (``/proc/loadavg``) minus this process's running threads, the least of a few
    samples ``gap_s`` apart (a persistent CPU-bound program is counted, a passing one
    is not). 0 where this cannot be read (not Linux). A reading younger than
    ``max_age_s`` (default :data:`BUSY_MAX_AGE_S`; 0: always read anew) is returned
    again."""
    global _busy_last
    age = BUSY_MAX_AGE_S if max_age_s is None else float(max_age_s)
    now = time.monotonic()
    if _busy_last is not None and age > 0 and now - _busy_last[0] < age:
        return _busy_last[1]
    n = _read_busy_cores(samples, gap_s)
    _busy_last = (time.monotonic(), n)
    return n


def _read_busy_cores(samples: int, gap_s: float) -> int:
    """:func:`busy_cores` from new samples."""
    best = None
    for k in range(samples):
        if k:
            time.sleep(gap_s)
        try:
            with open("/proc/loadavg") as fh:
                running = int(fh.read().split()[3].split("/")[0])
        except (OSError, ValueError, IndexError):
            return 0
        others = max(0, running - _own_running_threads())
        best = others if best is None else min(best, others)
    return int(best or 0)


def cpu_count() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def current_limit() -> int:
    """The Numba thread count in effect in this thread (a caller's limit)."""
    import numba

    return int(numba.get_num_threads())


def auto_threads(n_elements: int, cap: int | None = None) -> int:
    """The automatic thread count for a model of ``n_elements`` beam elements: 1 below
    :data:`PARALLEL_MIN_ELEMENTS`, else the cores not busy with other programs (at least
    1, at most ``cap``, default the Numba thread count in effect)."""
    top = min(max_threads(), current_limit() if cap is None else cap)
    if n_elements < PARALLEL_MIN_ELEMENTS or top <= 1:
        return 1
    free = cpu_count() - busy_cores()
    return max(1, min(top, free))


def choose_threads(n_elements: int, requested: int | str | None = None) -> int:
    """The thread count for a run: ``requested`` (an argument), else :func:`get_threads`,
    else :func:`auto_threads`; capped at :func:`max_threads`."""
    n = _parse(requested, "threads")
    if n is None:
        n = get_threads()
    if n is None:
        return auto_threads(n_elements)
    return min(n, max_threads())


def is_automatic(requested: int | str | None = None) -> bool:
    """True when neither ``requested``, :func:`set_threads` nor ``FIBREDYN_THREADS``
    fixes the count."""
    return _parse(requested, "threads") is None and get_threads() is None


@contextlib.contextmanager
def use_threads(n: int) -> Iterator[int]:
    """Run the block on ``n`` Numba threads (capped at :func:`max_threads`), restoring
    the previous count afterwards. Yields the count used."""
    import numba

    n = max(1, min(int(n), max_threads()))
    old = numba.get_num_threads()
    if n != old:
        numba.set_num_threads(n)
    try:
        yield n
    finally:
        if numba.get_num_threads() != old:
            numba.set_num_threads(old)


#: last winner per model-size class (log2 of the element count) and when it was timed
#: (``time.perf_counter`` s): the next tuner's guess, taken without timing again while
#: younger than RECHECK_S (the deposition builds a new sub-model simulation every few
#: hundred steps; each timed the other counts anew, twice, before this)
_last_choice: dict[int, tuple[int, float]] = {}


class ThreadTuner:
    """Picks the fastest thread count of a running simulation by timing blocks of steps.

    The run asks :meth:`next_block` for the thread count and the number of steps of its
    next block and reports the block's wall time to :meth:`record`. At the start every
    candidate (1, the free cores, all cores) is timed twice, alternately, in blocks of
    about :data:`PROBE_S` s, and the best time per step of each decides; then the
    winner runs in blocks of about 5 × :data:`PROBE_S`, and every :data:`RECHECK_S`
    seconds each other candidate is timed once more against the winner's last block.
    ``cap``: the most threads to try (default: the Numba thread count in effect).
    Results do not depend on the thread count, so switching is free of side effects;
    timing costs at most a few per cent of a run (a probe block on a slower count).
    """

    def __init__(self, n_elements: int, cap: int | None = None) -> None:
        self.cap = max(1, min(max_threads(), current_limit() if cap is None else int(cap)))
        top = self.cap
        self.key = max(0, int(n_elements)).bit_length()
        last = _last_choice.get(self.key)
        guess = last[0] if last is not None else auto_threads(n_elements, top)
        if n_elements < TUNE_MIN_ELEMENTS or top <= 1:
            self.candidates = [1]
        else:
            free = max(1, min(top, cpu_count() - busy_cores()))
            self.candidates = sorted({1, free, top})
        self.current = guess if guess in self.candidates else self.candidates[0]
        self.time_per_step: dict[int, float] = {}
        self._best_probe: dict[int, float] = {}
        others = [c for c in self.candidates if c != self.current]
        self._queue = ([self.current] + others) * 2 if others else []
        self._steps = 0  # steps per block (0: not known yet)
        self._next_check = float("inf")
        if others and last is not None and last[0] == self.current \
                and time.perf_counter() < last[1] + RECHECK_S:
            # a model of this size was timed moments ago: keep its winner until then
            self._queue = []
            self._next_check = last[1] + RECHECK_S

    def next_block(self) -> tuple[int, int]:
        """(threads, steps) of the next block."""
        if not self._queue and time.perf_counter() >= self._next_check:
            self._queue = [c for c in self.candidates if c != self.current]
            if self.current not in self.time_per_step:
                # a winner taken over from a recent timing, not yet run here: time it too
                self._queue.insert(0, self.current)
            self._best_probe = {}
        n = self._queue[0] if self._queue else self.current
        if self._steps == 0:
            return n, 10
        per = self.time_per_step.get(n, min(self.time_per_step.values()))
        target = PROBE_S if self._queue else 5.0 * PROBE_S
        return n, int(max(10, min(100_000, target / max(per, 1e-9))))

    def record(self, threads: int, steps: int, seconds: float) -> None:
        """Report that ``steps`` steps on ``threads`` threads took ``seconds``."""
        if steps <= 0:
            return
        per = seconds / steps
        self._steps = steps
        self.time_per_step[threads] = per
        if self._queue and self._queue[0] == threads:
            self._queue.pop(0)
            self._best_probe[threads] = min(self._best_probe.get(threads, float("inf")), per)
            if not self._queue:
                probes = dict(self._best_probe)
                if self.current not in probes:
                    probes[self.current] = self.time_per_step[self.current]
                self.current = min(probes, key=lambda c: (probes[c], c))
                _last_choice[self.key] = (self.current, time.perf_counter())
                self._next_check = time.perf_counter() + RECHECK_S
