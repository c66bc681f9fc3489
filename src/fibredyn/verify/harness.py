"""What the cases share: the result record and its builder, a probe that samples a
simulation, the cache of runs that several cases read, one-thread execution, and
running and tabulating a registry of cases. The case modules of
:mod:`fibredyn.verify` import this module and :mod:`.setups`, not each other."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..solver import Simulation

__all__ = ["CaseResult", "result", "status", "Probe", "CACHE", "cached", "clear_cache", "single_thread",
           "Registry", "run_case", "run_all", "format_table"]


@dataclass
class CaseResult:
    """Outcome of one verification case.

    ``rel_error`` is the relative error of ``computed`` w.r.t. ``reference``; for
    cases whose reference is 0 (closure, drift, balance errors) it is the computed
    error measure itself, already normalised (see ``note``). ``unit`` is the unit of
    ``reference`` and ``computed`` in fibredyn's system (µm, µs, µg → mN, GPa, nJ;
    "m/s" = µm/µs, "MHz" = 1/µs, "1" for ratios, strains and counts); "" where a case
    did not run to a result (an error). ``open_finding``: for a case that shows a known
    shortcoming of the model, the reason (where it is documented); such a case is
    expected to fail, is shown as "FAIL (open)" and does not fail the suite, and a
    test checks that it still fails (so that a fix promotes it to an ordinary case).
    """

    name: str
    reference: float
    computed: float
    rel_error: float
    tolerance: float
    passed: bool
    note: str = ""
    runtime_s: float = 0.0
    details: dict = field(default_factory=dict)
    unit: str = ""
    open_finding: str = ""

    @property
    def counts_as_failure(self) -> bool:
        """Whether this result fails the suite: a failed case that is no open finding."""
        return not self.passed and not self.open_finding


def result(name: str, reference: float, computed: float, tolerance: float, note: str = "",
           rel_error: float | None = None, passed: bool | None = None, *, unit: str,
           open_finding: str = "", **details) -> CaseResult:
    """The case's result: ``rel_error`` defaults to |computed − reference| / |reference|;
    it passes if ``rel_error`` is finite and within ``tolerance`` (and ``passed``, if
    given, is true). ``unit`` (required): the unit of ``reference`` and ``computed``
    (see :class:`CaseResult`); ``open_finding``: see :class:`CaseResult`."""
    if not isinstance(unit, str) or not unit.strip():
        raise ValueError(f"verification case {name!r}: unit = {unit!r}; allowed: the unit of "
                         "its reference and computed values, e.g. 'mN', 'm/s' or '1'")
    if rel_error is None:
        rel_error = abs(computed - reference) / abs(reference)
    rel_error = float(rel_error)
    ok = bool(np.isfinite(rel_error) and rel_error <= tolerance)
    if passed is not None:
        ok = ok and bool(passed)
    return CaseResult(name, float(reference), float(computed), rel_error, float(tolerance),
                      ok, note, 0.0, details, unit, open_finding)


class Probe:
    """Simulation output recording ``fn(sim)`` every ``every`` steps."""

    def __init__(self, fn: Callable[[Simulation], object], every: int = 1) -> None:
        self.fn = fn
        self.every = max(1, int(every))
        self.t: list[float] = []
        self.v: list = []

    def maybe_record(self, sim: Simulation, force: bool = False) -> None:
        if force or sim.state.step % self.every == 0:
            if self.t and self.t[-1] == sim.state.t:
                return
            self.t.append(sim.state.t)
            self.v.append(self.fn(sim))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.t), np.asarray(self.v)


CACHE: dict = {}


def cached(key, fn):
    """``fn()`` once per ``key`` (later calls return the stored result)."""
    if key not in CACHE:
        CACHE[key] = fn()
    return CACHE[key]


def clear_cache() -> None:
    """Forget shared runs (cases that read the same simulation share it)."""
    CACHE.clear()


@contextlib.contextmanager
def single_thread():
    """Run the Numba kernels on one thread for the duration (restored after).

    The verification models have 1–200 elements: there the parallel kernels' thread
    hand-off costs more than the work, and on a busy machine far more (measured:
    19 µs/step on one thread vs 120–2000 µs/step on two threads with one other
    CPU-bound process)."""
    try:
        import numba

        old = numba.get_num_threads()
        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001 - no threading layer: nothing to do
        old = None
    try:
        yield
    finally:
        if old is not None:
            numba.set_num_threads(old)


Registry = Sequence[tuple[str, Callable[..., CaseResult]]]


def run_case(name: str, quick: bool, cases: Registry) -> CaseResult:
    """Run one case by name (from ``cases``) on one Numba thread; an exception becomes
    a failed result naming it."""
    reg = cases
    fn = dict(reg).get(name)
    if fn is None:
        raise KeyError(f"verification case {name!r} is not known; "
                       f"allowed: {[n for n, _ in reg]}")
    t0 = time.perf_counter()
    try:
        with single_thread():
            res = fn(quick=quick)
    except Exception as exc:  # noqa: BLE001 - report, don't abort the suite
        res = CaseResult(name, math.nan, math.nan, math.inf, math.nan, False,
                         f"error: {type(exc).__name__}: {exc}")
    res.runtime_s = time.perf_counter() - t0
    return res


def run_all(quick: bool, names: Sequence[str] | None,
            progress: Callable[[CaseResult], None] | None, cases: Registry) -> list[CaseResult]:
    """Run every case of ``cases``, or those in ``names``, and return their results in
    order."""
    reg = cases
    out = []
    for name in ([n for n, _ in reg] if names is None else names):
        r = run_case(name, quick, reg)
        out.append(r)
        if progress is not None:
            progress(r)
    return out


def _fmt(v: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "nan"
    if v == 0.0:
        return "0"
    return f"{v:.6g}"


def format_table(results: Sequence[CaseResult], notes: bool = False) -> str:
    """Plain-text table: case, reference, computed, their unit, rel. error, tol,
    pass/fail (and time; with ``notes`` each row is followed by its note)."""
    head = ["case", "reference", "computed", "unit", "rel. error", "tol", "pass/fail",
            "time s"]
    rows = [[r.name, _fmt(r.reference), _fmt(r.computed), r.unit or "-", f"{r.rel_error:.2e}",
             f"{r.tolerance:.1e}", status(r), f"{r.runtime_s:.1f}"]
            for r in results]
    w = [max(len(h), *(len(row[i]) for row in rows)) if rows else len(h)
         for i, h in enumerate(head)]

    def line(cells):
        return "  ".join(c.ljust(w[i]) for i, c in enumerate(cells)).rstrip()

    out = [line(head), line(["-" * x for x in w])]
    for r, row in zip(results, rows, strict=True):
        out.append(line(row))
        if notes and r.note:
            out.append("    " + r.note)
    n_pass = sum(r.passed for r in results)
    n_open = sum(not r.passed and bool(r.open_finding) for r in results)
    tail = f"{n_pass}/{len(results)} passed"
    if n_open:
        tail += (f"; {n_open} FAIL (open): known shortcomings of the model, documented in "
                 "docs/verification.md (\"Open findings\"), not failures of this install")
    out.append(tail)
    return "\n".join(out)


def status(r: CaseResult) -> str:
    """A result's pass/fail word: pass, FAIL, or for an open finding FAIL (open) (or
    "pass (fixed?)" once it passes)."""
    if r.passed:
        return "pass (fixed?)" if r.open_finding else "pass"
    return "FAIL (open)" if r.open_finding else "FAIL"
