"""The layout of a study's output folder and the reading of its run folders.

::

    DIR/study.toml               copy of the study file (when loaded from one)
    DIR/study.json               the plan (PLAN_FILE): parameters, points, seeds, run ids
    DIR/.sweep.lock              held while a sweep writes the folder (LOCK_FILE)
    DIR/runs/<run_id>/           one run: run_case's files, study_run.json (RUN_SPEC_FILE,
                                 its spec), study_status.json (RUN_STATUS_FILE), error.txt
                                 if it failed

A run is *finished* when its manifest.json says so and its summary.json is readable
(:meth:`fibredyn.run_folder.RunFolder.finished`); the names of a run's own files are
:class:`~fibredyn.run_folder.RunFolder`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from fibredyn._files import now_iso, read_json, write_json, write_text
from fibredyn.errors import ConfigError
from fibredyn.run_folder import RunFolder

from .values import canon, label_value

if TYPE_CHECKING:
    from .grid import Study

__all__ = ["RUN_SPEC_FILE", "RUN_STATUS_FILE", "PLAN_FILE", "LOCK_FILE", "manifest_finished",
           "run_status", "plan_of", "n_finished_runs", "record_failure", "prepare_folder"]

RUN_SPEC_FILE = "study_run.json"
RUN_STATUS_FILE = "study_status.json"
PLAN_FILE = "study.json"
LOCK_FILE = ".sweep.lock"


def manifest_finished(run_dir: Path) -> bool:
    return RunFolder(run_dir).finished()


def run_status(run_dir: Path) -> tuple[str, str | None]:
    if manifest_finished(run_dir):
        return "finished", None
    err = run_dir / "error.txt"
    if err.is_file():
        try:
            first = err.read_text(encoding="utf-8", errors="replace").split("\n\n", 1)[0].strip()
        except OSError:
            first = "failed (error.txt unreadable)"
        return "failed", first or "failed"
    if RunFolder(run_dir).is_run() or (run_dir / RUN_STATUS_FILE).exists():
        return "incomplete", None
    return "pending", None


def plan_of(out: Path) -> dict[str, Any] | None:
    plan = read_json(out / PLAN_FILE)
    return plan if isinstance(plan, dict) else None


def n_finished_runs(out: Path) -> int:
    runs = out / "runs"
    return sum(1 for rd in runs.iterdir() if manifest_finished(rd)) if runs.is_dir() else 0


def record_failure(run_dir: Path, run_id: str, message: str, detail: str = "") -> dict:
    """Written by the driver when the worker could not (it died, or Dask lost it)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text(run_dir / "error.txt", f"{message}\n\n{detail}".rstrip() + "\n")
    status = {"run_id": run_id, "status": "failed", "error": message, "ended": now_iso(),
              "recorded_by": "study driver"}
    write_json(run_dir / RUN_STATUS_FILE, status)
    return status



def prepare_folder(study: Study, out: Path) -> None:
    """Write the plan and the run specs; refuse a folder of a different study."""
    specs = study.runs()
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for spec in specs:
        rd = runs_dir / spec.run_id
        new = spec.record()
        old = read_json(rd / RUN_SPEC_FILE)
        if isinstance(old, dict):
            for key in ("seed", "overrides", "config"):
                if canon(old.get(key)) != canon(new[key]):
                    what = key
                    if key == "config" and isinstance(old.get(key), dict):
                        what = "config " + first_difference(old[key], new[key])
                    raise ConfigError(
                        f"{out} holds run {spec.run_id} of a different study ({what} "
                        "differs); use a new output directory, or delete that one to start over")
            continue
        rd.mkdir(parents=True, exist_ok=True)
        write_json(rd / RUN_SPEC_FILE, new)
    write_json(out / PLAN_FILE, study.plan())
    if study.source_text is not None:
        write_text(out / "study.toml", study.source_text)


def first_difference(a: Any, b: Any, prefix: str = "") -> str:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            if canon(a.get(k)) != canon(b.get(k)):
                return first_difference(a.get(k), b.get(k), f"{prefix}{k}.")
    return f"{prefix.rstrip('.')}: {label_value(a)} in the folder, {label_value(b)} now"
