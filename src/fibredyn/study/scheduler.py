"""Execution of a study: :func:`run_study` runs every unfinished run of a study into
its folder (resume), in this process, in a local process pool (spawn; one Numba
thread per worker) or on a Dask cluster; a second sweep on the same folder is
refused (a lock file); Ctrl-C cancels the queue and stops the workers; a worker that
dies is retried and its run isolated."""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fibredyn._files import now_iso, read_json, write_json
from fibredyn.errors import ConfigError, FibredynError

from .aggregate import aggregate, collect
from .folder import LOCK_FILE, RUN_STATUS_FILE, manifest_finished, prepare_folder, record_failure
from .grid import RunSpec, Study
from .report import report
from .values import one_line
from .worker import init_worker, run_one

__all__ = ["StudyResult", "run_study"]


@dataclass
class StudyResult:
    """What :func:`run_study` did.

    table : one row per run (:func:`collect`); summary : :func:`aggregate` of it.
    n_run : runs executed now; n_skipped : already finished before (resume);
    failed : run id → error message for the runs that failed now.
    files : the report files written; report : the :class:`ReportResult`.
    """

    study: Study
    out_dir: Path
    table: Any
    summary: Any
    n_runs: int
    n_run: int
    n_skipped: int
    n_finished: int
    n_failed: int
    failed: dict[str, str]
    wall_s: float
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    report: Any = None

    @property
    def ok(self) -> bool:
        return self.n_failed == 0 and self.n_finished == self.n_runs

@contextlib.contextmanager
def _sweep_lock(out: Path) -> Iterator[None]:
    """Refuse a second sweep writing the same folder at the same time."""
    lock = out / LOCK_FILE
    me = {"host": socket.gethostname(), "pid": os.getpid(), "since": now_iso()}
    for attempt in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            other = read_json(lock) or {}
            alive = True
            if other.get("host") == me["host"] and isinstance(other.get("pid"), int):
                try:
                    os.kill(other["pid"], 0)
                except ProcessLookupError:
                    alive = False
                except (PermissionError, OverflowError):
                    alive = True
            if alive or attempt == 2:
                raise FibredynError(
                    f"{out} is in use by another sweep (pid {other.get('pid')} on "
                    f"{other.get('host')}, since {other.get('since')}); if that process "
                    f"is gone, delete {lock}") from None
            with contextlib.suppress(FileNotFoundError):
                lock.unlink()  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as fh:
            json.dump(me, fh)
        break
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()

def run_study(study: Study, out_dir: str | os.PathLike, workers: int | None = None,
              scheduler: Any = None, progress: bool = True,
              run_fn: Callable[..., Any] | None = None, *,
              threads_per_worker: int | None = None, experiment: Any = None,
              make_report: bool = True, max_pool_restarts: int = 2) -> StudyResult:
    """Run every run of ``study`` that has not finished yet into ``out_dir``.

    workers : local processes (None: all local cores; 1: in this process).
    scheduler : a Dask scheduler address (``"tcp://host:8786"``) or a
        ``distributed.Client``; then Dask's scheduler places the runs.
    run_fn : ``run_fn(config, run_dir, progress=False)`` (default
        :func:`fibredyn.case.run_case`); must be a module-level function for
        workers > 1 (it is pickled).
    threads_per_worker : Numba threads per run (default 1 with a pool or Dask,
        unchanged in-process).
    experiment : measured curves (CSV paths or Curve objects) for the report's
        comparison; read before any run starts.
    make_report : rebuild tables and plots at the end (:func:`report`); without it
        only ``results.csv``/``.parquet`` are written.
    max_pool_restarts : when a worker process dies (out of memory, a crash), the runs
        it took down are retried (those that had started: one at a time, to find the
        culprit); a run whose worker died more than this many times is recorded as
        failed.

    A failing run is recorded (``runs/<id>/error.txt``, status "failed") and the
    others go on. The tables and plots are rebuilt from the run folders at the end
    (:func:`report`).
    """
    t_start = time.perf_counter()
    if run_fn is None:
        from fibredyn.case import run_case

        run_fn = run_case
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers = {workers!r}: must be an integer >= 1 (or None for all cores)")
    if threads_per_worker is not None and (isinstance(threads_per_worker, bool)
                                           or not isinstance(threads_per_worker, int)
                                           or threads_per_worker < 1):
        raise ConfigError(f"threads_per_worker = {threads_per_worker!r}: must be an integer >= 1")
    if scheduler is not None and workers is not None:
        raise ConfigError("workers and scheduler exclude each other: with a Dask scheduler "
                          "the cluster's workers run the study")
    if isinstance(max_pool_restarts, bool) or not isinstance(max_pool_restarts, int) \
            or max_pool_restarts < 0:
        raise ConfigError(f"max_pool_restarts = {max_pool_restarts!r}: must be an integer >= 0")
    if experiment is None and study.experiment:
        experiment = list(study.experiment)
    if experiment is not None:  # a bad curve file fails before anything runs
        from fibredyn.experiment import load_curves

        experiment = load_curves(experiment)
    specs = study.runs()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FibredynError(f"cannot create output directory {str(out)!r} ({exc})") from None

    failed: dict[str, str] = {}
    notes: list[str] = []
    n_run = 0
    with _sweep_lock(out):
        prepare_folder(study, out)
        runs_dir = out / "runs"
        pending = [s for s in specs if not manifest_finished(runs_dir / s.run_id)]
        n_skipped = len(specs) - len(pending)

        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(specs), initial=n_skipped, desc=study.name, unit="run",
                       dynamic_ncols=True, file=sys.stderr)

        def note(status: dict[str, Any]) -> None:
            nonlocal n_run
            n_run += 1
            if status.get("status") != "finished":
                failed[status["run_id"]] = status.get("error") or "failed"
            if bar is not None:
                bar.update(1)
                if failed:
                    bar.set_postfix(failed=len(failed), refresh=False)

        try:
            if not pending:
                pass
            elif scheduler is not None:
                _run_dask(pending, runs_dir, run_fn, scheduler,
                          1 if threads_per_worker is None else threads_per_worker, note, notes)
            else:
                n_workers = min(_local_cores() if workers is None else workers, len(pending))
                if n_workers <= 1:
                    for spec in pending:
                        note(run_one(spec.run_id, spec.config, str(runs_dir / spec.run_id),
                                      run_fn, threads_per_worker))
                else:
                    _run_pool(pending, runs_dir, run_fn, n_workers,
                              1 if threads_per_worker is None else threads_per_worker,
                              note, max_pool_restarts)
        finally:
            if bar is not None:
                bar.close()

    files: list[Path] = []
    table = summary = rep = None
    if make_report:
        rep = report(out, experiment=experiment)
        table, summary, files = rep.table, rep.summary, rep.files
        notes.extend(rep.notes)
    else:
        table = collect(out, write=True)
        summary = aggregate(table)
    if len(table):  # the folders have the last word
        final = dict(zip(table["run_id"], table["status"], strict=True))
        failed = {k: v for k, v in failed.items() if final.get(k) == "failed"}
    n_finished = int((table["status"] == "finished").sum()) if len(table) else 0
    n_failed = int((table["status"] == "failed").sum()) if len(table) else 0
    return StudyResult(study=study, out_dir=out, table=table, summary=summary,
                       n_runs=len(specs), n_run=n_run, n_skipped=n_skipped,
                       n_finished=n_finished, n_failed=n_failed, failed=failed,
                       wall_s=time.perf_counter() - t_start, files=files, notes=notes,
                       report=rep)


@contextlib.contextmanager
def _env(**values: str) -> Iterator[None]:
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_pool(pending: list[RunSpec], runs_dir: Path, run_fn, n_workers: int, threads: int,
              note: Callable[[dict], None], max_restarts: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    try:
        pickle.dumps(run_fn)
    except Exception as exc:
        raise ConfigError(f"run_fn {run_fn!r} cannot be sent to worker processes ({exc}); "
                          "use a module-level function, or workers=1") from None
    ctx = mp.get_context("spawn")
    tv = str(threads)
    # A worker that dies (out of memory, a crash in compiled code) breaks the whole
    # pool and every run in it. Runs that had not started are innocent and go back
    # to the queue; runs that had started are suspects and are retried one at a time
    # (a one-worker pool), where a death names the culprit. A culprit is recorded as
    # failed after max_restarts + 1 deaths.
    todo = list(pending)
    suspects: list[RunSpec] = []
    deaths: dict[str, int] = {}
    n_round = 0
    while todo or suspects:
        isolate = bool(suspects)
        batch = suspects if isolate else todo
        if isolate:
            suspects = []
        else:
            todo = []
        n_round += 1
        token = f"{os.getpid()}-{n_round}-{time.time_ns()}"
        broken: list[RunSpec] = []
        # children inherit the environment at start: Numba reads its thread count
        # when it is first imported there
        # workers start with SIGINT ignored (a Ctrl-C while one imports would print
        # its traceback) until _init_worker installs its handler; the workers are all
        # started by the submits below (spawn: on demand, from this thread)
        with _env(NUMBA_NUM_THREADS=tv, OMP_NUM_THREADS=tv, OPENBLAS_NUM_THREADS=tv,
                  MKL_NUM_THREADS=tv), _sigint_ignored():
            ex = ProcessPoolExecutor(max_workers=1 if isolate else min(n_workers, len(batch)),
                                     mp_context=ctx, initializer=init_worker,
                                     initargs=(threads, os.getpid()))
            try:
                futs = {ex.submit(run_one, s.run_id, s.config, str(runs_dir / s.run_id),
                                  run_fn, threads, token): s for s in batch}
            except BaseException:
                _stop_pool(ex, {})
                raise
        try:
            for fut in as_completed(futs):
                spec = futs[fut]
                try:
                    status = fut.result()
                except BrokenProcessPool:
                    broken.append(spec)
                    continue
                except Exception as exc:  # e.g. the config could not be pickled
                    status = record_failure(runs_dir / spec.run_id, spec.run_id, one_line(exc),
                                             traceback.format_exc())
                note(status)
        except BaseException:
            _stop_pool(ex, futs)
            raise
        ex.shutdown(wait=True)
        for spec in sorted(broken, key=lambda sp: sp.run_id):
            rd = runs_dir / spec.run_id
            if manifest_finished(rd):  # it finished; the pool broke before it reported
                st = read_json(rd / RUN_STATUS_FILE) or {}
                if st.get("status") != "finished":
                    st.update(run_id=spec.run_id, status="finished", error=None,
                              ended=st.get("ended") or now_iso(), recorded_by="study driver")
                    with contextlib.suppress(OSError):
                        write_json(rd / RUN_STATUS_FILE, st)
                note(st)
                continue
            st = read_json(rd / RUN_STATUS_FILE) or {}
            # started in this round (not a "running" left by an earlier round)
            started = st.get("status") == "running" and st.get("attempt") == token
            if not started:
                (suspects if isolate else todo).append(spec)
            elif not isolate:
                suspects.append(spec)
            else:
                deaths[spec.run_id] = deaths.get(spec.run_id, 0) + 1
                if deaths[spec.run_id] > max_restarts:
                    n = deaths[spec.run_id]
                    note(record_failure(
                        rd, spec.run_id,
                        f"its worker process died while running it ({n} time"
                        f"{'s' if n > 1 else ''}: out of memory, or a crash in compiled "
                        "code); rerun the study to retry it"))
                else:
                    suspects.append(spec)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored inside the block (in the main thread; elsewhere a no-op).
    Processes started meanwhile inherit the ignored disposition."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _stop_pool(ex: Any, futs: Mapping[Any, Any], grace_s: float = 2.0) -> None:
    """Stop a process pool now (Ctrl-C, or an error in the driver): cancel the queued
    runs, pass SIGINT on to the workers (a run records that it was interrupted, then
    its worker ends), and kill any worker still alive after ``grace_s`` seconds.
    Finished runs are on disk already. A second Ctrl-C meanwhile is ignored. The
    pool's manager thread may fail while its workers are killed under it (a pipe cut in
    mid-message); that error is the expected end of a stopped pool, not news for the
    user, so it is not printed."""
    mgr = getattr(ex, "_executor_manager_thread", None)
    prev_hook = threading.excepthook

    def hook(args: Any) -> None:
        if mgr is None or args.thread is not mgr:
            prev_hook(args)

    threading.excepthook = hook
    with _sigint_ignored():
        for f in futs:
            f.cancel()
        procs = list((getattr(ex, "_processes", None) or {}).values())
        for p in procs:
            with contextlib.suppress(Exception):
                if p.is_alive():
                    os.kill(p.pid, signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(max(0.0, deadline - time.monotonic()))
        for p in procs:
            with contextlib.suppress(Exception):
                if p.is_alive():
                    p.kill()
                    p.join(1.0)
        ex.shutdown(wait=True, cancel_futures=True)


def _dask_client(scheduler: Any):
    """(client, owned) for an address or an existing Client."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise FibredynError("--scheduler needs Dask's distributed scheduler, an optional "
                            "extra: pip install 'fibredyn[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if isinstance(scheduler, str):
        try:
            return Client(scheduler, timeout="20s"), True
        except (OSError, TimeoutError, ValueError) as exc:
            raise FibredynError(f"cannot connect to the Dask scheduler at {scheduler!r} "
                                f"({one_line(exc)})") from None
    raise ConfigError(f"scheduler = {scheduler!r}: expected an address such as "
                      "'tcp://host:8786' or a dask.distributed.Client")


def _run_dask(pending: list[RunSpec], runs_dir: Path, run_fn, scheduler: Any, threads: int,
              note: Callable[[dict], None], notes: list[str]) -> None:
    from dask.distributed import as_completed

    client, owned = _dask_client(scheduler)
    futs = {}
    try:
        with contextlib.suppress(Exception):
            per_worker = client.nthreads()
            if per_worker and max(per_worker.values()) > 1:
                notes.append(
                    f"Dask workers have up to {max(per_worker.values())} threads, so several "
                    "runs share one process (each limited to "
                    f"{threads} Numba thread(s)); for isolated runs start the workers with "
                    "--nthreads 1 (Numba's workqueue threading layer is not thread-safe)")
        for s in pending:
            f = client.submit(run_one, s.run_id, s.config, str(runs_dir / s.run_id),
                              run_fn, threads, pure=False, key=f"fibredyn-run-{s.run_id}-"
                              f"{os.getpid()}-{time.monotonic_ns()}")
            futs[f.key] = (f, s)
        for fut in as_completed([f for f, _ in futs.values()]):
            spec = futs[fut.key][1]
            try:
                status = fut.result()
            except Exception as exc:  # KilledWorker, lost data, cancelled ...
                if manifest_finished(runs_dir / spec.run_id):
                    status = {"run_id": spec.run_id, "status": "finished"}
                else:
                    status = record_failure(runs_dir / spec.run_id, spec.run_id,
                                             f"Dask could not run it: {one_line(exc)}",
                                             traceback.format_exc())
            note(status)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel([f for f, _ in futs.values()])
        raise
    finally:
        if owned:
            with contextlib.suppress(Exception):
                client.close()



def _local_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)
