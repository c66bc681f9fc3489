"""Pictures drawn beside the run: a second process draws a run's figures while the run
computes, on a core the run leaves idle.

A run of a small model (the paper's case 2) steps on one thread, and its pictures took
a quarter of its time on a 2-core machine (docs/performance.md "Pictures beside the
run"). A :class:`Painter` hands each picture (a top-level function returning
``{name: path}``) to one worker process when at least two cores are free at the start
of the run and the process-wide thread setting allows more than one
(:func:`fibredyn.threads.get_threads`: ``--threads 1`` keeps a run to one core);
otherwise every picture is drawn at once, in this process, as before. The pictures are
the same files either way (the same matplotlib code on the Agg canvas).

Nothing drawn is lost and nothing is left half done: :meth:`Painter.finish` waits for
every picture and adds its path to the run's ``paths``; a picture the worker could not
draw (it crashed, or its job raised) is drawn again here, where an error is the run's
error as before. After a failed or interrupted run, ``finish(strict=False)`` keeps
the pictures that were drawn and drops the others without an error. The worker ignores
Ctrl-C (the run's process handles it) and is started with ``spawn`` (no fork of a
process with Numba's threads). The worker does not outlive its run: when the run's
process is gone (``kill -9``, a crash) the worker exits within a second
(:func:`fibredyn._parent_watch.exit_with_parent`), and with it multiprocessing's
resource tracker, so that
nothing holds the run's stdout (``fibredyn run … | tee log`` returns).

Example::

    with Painter.for_run(plots=True) as painter:
        painter.draw(draw_views, network, path, title)   # in the worker, if any
        ...                                              # the run goes on meanwhile
        painter.finish(paths)
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ._parent_watch import exit_with_parent

__all__ = ["Painter", "MODE", "use_worker"]

#: "auto" (a worker when :func:`use_worker` says so), "process" (always a worker) or
#: "inline" (never); for tests and benchmarks
MODE = "auto"

#: a picture job: a picklable top-level function and its arguments, returning
#: ``{name: path}`` of what it wrote
Job = tuple[Callable[..., dict[str, Path]], tuple[Any, ...]]


def use_worker() -> bool:
    """Whether a run's pictures go to a worker process: :data:`MODE`, or (``"auto"``)
    at least two cores free of other programs now and no process-wide thread setting
    of 1 (:func:`fibredyn.threads.set_threads`, the CLI's ``--threads``)."""
    if MODE in ("process", "inline"):
        return MODE == "process"
    from fibredyn import threads

    n = threads.get_threads()
    if n is not None and n < 2:
        return False
    return threads.cpu_count() - threads.busy_cores() >= 2


def _init_worker(parent_pid: int | None = None) -> None:
    """The worker leaves Ctrl-C to the run's process, exits when the run's process
    ``parent_pid`` is gone (:func:`fibredyn._parent_watch.exit_with_parent`) and loads
    matplotlib while the run generates its network."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent_pid is not None:
        exit_with_parent(parent_pid)
    import matplotlib.backends.backend_agg  # noqa: F401

    import fibredyn.network.plots  # noqa: F401
    import fibredyn.plots  # noqa: F401


class Painter:
    """Draws pictures now or in one worker process (see the module doc).

    Parameters
    ----------
    worker : draw in a worker process (started now) instead of at once.
    """

    def __init__(self, worker: bool = False) -> None:
        self._pool: ProcessPoolExecutor | None = None
        if worker:
            try:
                self._pool = ProcessPoolExecutor(
                    1, mp_context=multiprocessing.get_context("spawn"),
                    initializer=_init_worker, initargs=(os.getpid(),))
                self._pool.submit(int)  # start the worker now (it imports meanwhile)
            except (OSError, RuntimeError):  # no processes here: draw inline
                self._pool = None
        self._jobs: list[tuple[Job, Future | None, dict[str, Path] | None]] = []

    @classmethod
    def for_run(cls, plots: bool) -> Painter:
        """A painter for a run: a worker when the run draws pictures and
        :func:`use_worker` allows it."""
        return cls(worker=bool(plots) and use_worker())

    @property
    def in_worker(self) -> bool:
        """Whether pictures are drawn by a worker process."""
        return self._pool is not None

    def draw(self, fn: Callable[..., dict[str, Path]], *args: Any) -> None:
        """Draw ``fn(*args)`` (a picklable top-level function returning ``{name:
        path}``) in the worker, or now when there is none."""
        job: Job = (fn, args)
        if self._pool is not None:
            try:
                self._jobs.append((job, self._pool.submit(fn, *args), None))
                return
            except (BrokenProcessPool, RuntimeError):
                self._pool = None
        self._jobs.append((job, None, fn(*args)))

    def draw_here(self, fn: Callable[..., dict[str, Path]], *args: Any) -> None:
        """Draw ``fn(*args)`` now, in this process (the share of the pictures the run's
        own process draws while the worker draws others)."""
        self._jobs.append(((fn, args), None, fn(*args)))

    def finish(self, paths: dict[str, Path], strict: bool = True) -> None:
        """Wait for every picture and add its paths to ``paths``. A picture the worker
        failed is drawn again here (``strict``: its error propagates); ``strict=False``
        (after a failed run) keeps what was drawn and drops the rest silently."""
        jobs, self._jobs = self._jobs, []
        for (fn, args), fut, done in jobs:
            if done is None and fut is not None:
                try:
                    done = fut.result()
                except Exception:  # noqa: BLE001 - a crash or an error: drawn again here
                    if not strict:
                        continue
                    done = fn(*args)
            if done:
                paths.update(done)

    def close(self) -> None:
        """Stop the worker (after :meth:`finish`; pending pictures are cancelled)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Painter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
