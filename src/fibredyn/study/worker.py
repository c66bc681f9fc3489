"""What runs in a worker: one run of a study into its folder, its status file, its
warnings, its thread count, and the worker's Ctrl-C handling (:func:`run_one`,
:func:`init_worker`). A failure of the run is recorded, never raised."""

from __future__ import annotations

import contextlib
import inspect
import os
import signal
import socket
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from fibredyn._files import atomic_output, now_iso, write_json, write_text
from fibredyn._parent_watch import exit_with_parent
from fibredyn.errors import ConfigError, FibredynError
from fibredyn.run_folder import RunFolder

from .folder import RUN_STATUS_FILE, manifest_finished
from .values import one_line

__all__ = ["init_worker", "run_one", "limit_numba_threads"]

_IN_POOL_WORKER = False
#: in a pool worker: a run is executing (Ctrl-C interrupts it) / it was interrupted
_WORKER_RUNNING = False
_WORKER_INTERRUPTED = False


def _worker_sigint(signum: int, frame: Any) -> None:
    """SIGINT in a pool worker (Ctrl-C reaches every process of the terminal's group,
    and the driver forwards it): the first one interrupts the run in progress, which
    records what it has and ends the worker (:func:`run_one`); an idle worker ends at
    once; further ones are ignored while the run writes its files."""
    global _WORKER_INTERRUPTED
    if _WORKER_INTERRUPTED:
        return
    _WORKER_INTERRUPTED = True
    if not _WORKER_RUNNING:
        os._exit(130)
    raise KeyboardInterrupt


def init_worker(threads: int | None, parent_pid: int | None = None) -> None:
    """ProcessPool initializer: one (or ``threads``) Numba/BLAS threads per worker;
    Ctrl-C handled by :func:`_worker_sigint`; the worker ends when the study's process
    ``parent_pid`` is gone (:func:`fibredyn._parent_watch.exit_with_parent`: a killed
    sweep leaves no worker behind)."""
    global _IN_POOL_WORKER
    _IN_POOL_WORKER = True
    if parent_pid is not None:
        exit_with_parent(parent_pid)
    with contextlib.suppress(ValueError, OSError):
        signal.signal(signal.SIGINT, _worker_sigint)
    if threads:
        for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "MKL_NUM_THREADS"):
            os.environ[var] = str(threads)
        limit_numba_threads(threads, import_it=False)


def limit_numba_threads(threads: int, import_it: bool) -> int | None:
    """Set this thread's Numba thread count; returns the previous one (None if Numba
    is not loaded and ``import_it`` is false)."""
    if "numba" not in sys.modules and not import_it:
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    prev = numba.get_num_threads()
    # numba.config sets its NUMBA_* attributes at run time (invisible to type checkers)
    numba_config: Any = numba.config
    numba.set_num_threads(max(1, min(int(threads), numba_config.NUMBA_NUM_THREADS)))
    return prev


def _complete_outputs(run_dir: Path, result: Any) -> None:
    """Fill in what a run function returned but did not write (run_case writes all)."""
    folder = RunFolder(run_dir)
    if not folder.file("summary").exists() and getattr(result, "summary", None) is not None:
        write_json(folder.file("summary"), result.summary)
    curve = getattr(result, "curve", None)
    if not folder.file("curve").exists() and curve is not None and hasattr(curve, "to_csv"):
        with atomic_output(folder.file("curve"), "w") as fh:
            curve.to_csv(fh, index=False)
    if not folder.file("manifest").exists():
        write_json(folder.file("manifest"), {"finished": True, "written_by": "fibredyn.study"})


@contextlib.contextmanager
def _captured_warnings(into: list[str], enabled: bool) -> Iterator[None]:
    """Collect warnings of a run (they go to study_status.json and the table instead
    of scrolling through the progress bar). Not in Dask worker threads: the warnings
    machinery is process-global."""
    if not enabled:
        yield
        return
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            for w in rec:
                text = f"{w.category.__name__}: {w.message}"
                if text not in into:
                    into.append(text)


def _call_run_fn(run_fn: Callable[..., Any], config: Any, rd: Path) -> Any:
    """``run_fn(config, rd, progress=False)``; a folder left by an earlier attempt is
    resumed (``resume=True``: run_case reuses a finished deposition) when the run
    function supports it."""
    try:
        accepts_resume = "resume" in inspect.signature(run_fn).parameters
    except (TypeError, ValueError):
        accepts_resume = False
    if accepts_resume and RunFolder(rd).is_run():
        try:
            return run_fn(config, rd, progress=False, resume=True)
        except ConfigError as exc:
            if not str(exc).startswith("resume"):
                raise
            # the earlier attempt's files cannot be reused: start from scratch
    return run_fn(config, rd, progress=False)


def run_one(run_id: str, config: Any, run_dir: str, run_fn: Callable[..., Any],
             threads: int | None = None, attempt: str | None = None) -> dict[str, Any]:
    """Run one case into ``run_dir`` and record its status there; never raises for a
    failure of the run itself (the failure is written to ``error.txt``).

    ``attempt`` is a token of the pool round that started it, written to the status
    file so that the driver can tell a run that started in this round from one left
    "running" by an earlier round."""
    rd = Path(run_dir)
    rd.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(FileNotFoundError):
        (rd / "error.txt").unlink()
    status: dict[str, Any] = {"run_id": run_id, "status": "running", "host": socket.gethostname(),
                              "pid": os.getpid(), "started": now_iso(), "started_ts": time.time()}
    if attempt is not None:
        status["attempt"] = attempt
    write_json(rd / RUN_STATUS_FILE, status)
    prev = None
    if threads and not _IN_POOL_WORKER:
        prev = limit_numba_threads(threads, import_it=True)
    t0 = time.perf_counter()
    caught: list[str] = []
    global _WORKER_RUNNING
    try:
        _WORKER_RUNNING = True
        with _captured_warnings(caught, enabled=_IN_POOL_WORKER or threading.current_thread()
                                is threading.main_thread()):
            result = _call_run_fn(run_fn, config, rd)
        _WORKER_RUNNING = False
        _complete_outputs(rd, result)
        if not manifest_finished(rd):
            raise FibredynError("the run returned but its manifest.json does not say "
                                "finished (or summary.json is missing)")
    except KeyboardInterrupt:
        _WORKER_RUNNING = False
        status.update(status="interrupted", error="interrupted (Ctrl-C)", ended=now_iso(),
                      wall_s=round(time.perf_counter() - t0, 3))
        with contextlib.suppress(OSError):
            write_json(rd / RUN_STATUS_FILE, status)
        if _IN_POOL_WORKER:  # end this worker: it must not take the next queued run
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os._exit(130)
        raise
    except Exception as exc:
        _WORKER_RUNNING = False
        msg = one_line(exc)
        with contextlib.suppress(OSError):
            write_text(rd / "error.txt", f"{msg}\n\n{traceback.format_exc()}")
        status.update(status="failed", error=msg)
    else:
        status.update(status="finished", error=None)
    finally:
        if prev is not None:
            with contextlib.suppress(Exception):
                import numba

                numba.set_num_threads(prev)
    if caught:
        status["warnings"] = caught
    status.update(ended=now_iso(), wall_s=round(time.perf_counter() - t0, 3))
    with contextlib.suppress(OSError):
        write_json(rd / RUN_STATUS_FILE, status)
    return status
