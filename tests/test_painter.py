"""Pictures drawn beside the run (fibredyn.painter): the same files from the worker as
drawn here, every path reaches the run's ``paths``, a picture the worker failed is
drawn again here, and after a failed run what was drawn is kept."""

from __future__ import annotations

import hashlib
import os
import signal
from pathlib import Path

import pytest

from fibredyn import painter as painter_mod
from fibredyn import threads
from fibredyn.case import run_case
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.painter import Painter
from orphans import running, start_parent, survivors_of_kill


# -- picture jobs (top level: they travel to the worker by reference) ---------------
def write_pid(path: Path, key: str) -> dict[str, Path]:
    """Writes the drawing process's pid to ``path``."""
    path.write_text(str(os.getpid()))
    return {key: path}


def fail_in_worker(parent: int, path: Path, key: str) -> dict[str, Path]:
    """Raises in any process but ``parent``; writes ``path`` there."""
    if os.getpid() != parent:
        raise RuntimeError("drawn in the worker: fails")
    path.write_text("here")
    return {key: path}


def crash_in_worker(parent: int, path: Path, key: str) -> dict[str, Path]:
    """Kills the worker process; writes ``path`` in ``parent``."""
    if os.getpid() != parent:
        os._exit(3)
    path.write_text("here")
    return {key: path}


def always_fails(path: Path, key: str) -> dict[str, Path]:
    raise ValueError("this picture cannot be drawn")


def test_worker_draws_in_another_process_and_paths_arrive_at_finish(tmp_path):
    paths: dict[str, Path] = {}
    with Painter(worker=True) as p:
        assert p.in_worker
        p.draw(write_pid, tmp_path / "a.txt", "a")
        p.draw_here(write_pid, tmp_path / "b.txt", "b")
        assert "a" not in paths  # not before finish
        p.finish(paths)
    assert set(paths) == {"a", "b"}
    assert int((tmp_path / "a.txt").read_text()) != os.getpid()
    assert int((tmp_path / "b.txt").read_text()) == os.getpid()


def test_without_a_worker_everything_is_drawn_at_once(tmp_path):
    p = Painter()
    assert not p.in_worker
    p.draw(write_pid, tmp_path / "a.txt", "a")
    assert int((tmp_path / "a.txt").read_text()) == os.getpid()  # already drawn
    paths: dict[str, Path] = {}
    p.finish(paths)
    assert paths == {"a": tmp_path / "a.txt"}


@pytest.mark.parametrize("job", [fail_in_worker, crash_in_worker])
def test_a_picture_the_worker_failed_is_drawn_again_here(tmp_path, job):
    paths: dict[str, Path] = {}
    with Painter(worker=True) as p:
        p.draw(job, os.getpid(), tmp_path / "a.txt", "a")
        p.finish(paths)
        # after a crash the painter goes on (drawing here)
        p.draw(write_pid, tmp_path / "b.txt", "b")
        p.finish(paths)
    assert (tmp_path / "a.txt").read_text() == "here"
    assert set(paths) == {"a", "b"}


def test_strict_finish_raises_the_pictures_error_and_lenient_finish_drops_it(tmp_path):
    with Painter(worker=True) as p:
        p.draw(always_fails, tmp_path / "a.txt", "a")
        with pytest.raises(ValueError, match="cannot be drawn"):
            p.finish({})
    paths: dict[str, Path] = {}
    with Painter(worker=True) as p:
        p.draw(write_pid, tmp_path / "b.txt", "b")
        p.draw(always_fails, tmp_path / "a.txt", "a")
        p.finish(paths, strict=False)
    assert set(paths) == {"b"}


def test_use_worker_follows_the_mode_and_the_thread_setting(monkeypatch):
    monkeypatch.setattr(painter_mod, "MODE", "inline")
    assert not painter_mod.use_worker()
    monkeypatch.setattr(painter_mod, "MODE", "process")
    assert painter_mod.use_worker()
    monkeypatch.setattr(painter_mod, "MODE", "auto")
    threads.set_threads(1)  # --threads 1: the run keeps to one core
    try:
        assert not painter_mod.use_worker()
        assert not Painter.for_run(plots=True).in_worker
    finally:
        threads.set_threads(None)
    monkeypatch.setattr(threads, "busy_cores", lambda *a, **k: threads.cpu_count() - 1)
    assert not painter_mod.use_worker()  # one free core: drawn here, as before
    assert not Painter.for_run(plots=False).in_worker


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.md5(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.png"))}


def test_a_run_draws_the_same_pictures_in_the_worker_as_here(tmp_path, monkeypatch):
    cfg = apply_overrides(CaseConfig.smoke(), {"output.vtk_frames": 0})
    found = {}
    for mode in ("inline", "process"):
        monkeypatch.setattr(painter_mod, "MODE", mode)
        res = run_case(cfg, tmp_path / mode)
        found[mode] = (_digests(tmp_path / mode),
                       sorted(k for k in res.paths if k.endswith(("figure", "strain",
                                                                  "orientation", "energies",
                                                                  "snapshots"))
                              or k.startswith("network_views")))
    assert found["inline"][0] == found["process"][0]
    assert len(found["inline"][0]) >= 6  # views, curve, orientation, energies, …
    assert found["inline"][1] == found["process"][1]
    assert {"network_views_initial", "network_views_deposited", "force_strain",
            "paper_figure"} <= set(found["process"][1])


# -- a killed run leaves no worker behind ---------------------------------------------
_KILLED_PARENT = r"""
import sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from multiprocessing import resource_tracker
from fibredyn.painter import Painter
from test_painter import sleep_in_worker, write_pid
out = Path(sys.argv[2])
p = Painter(worker=True)
assert p.in_worker
p.draw(write_pid, out / "worker.pid", "pid")
if sys.argv[3] == "busy":
    p.draw(sleep_in_worker, 600.0)
while not (out / "worker.pid").exists():
    time.sleep(0.02)
(out / "tracker.pid").write_text(str(resource_tracker._resource_tracker._pid))
(out / "ready").write_text("")
time.sleep(600)
"""


def sleep_in_worker(seconds: float) -> dict[str, Path]:
    """A picture that takes ``seconds`` (the worker is busy when its parent dies)."""
    import time

    time.sleep(seconds)
    return {}


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="no SIGKILL here")
@pytest.mark.parametrize("state", ["idle", "busy"])
def test_the_worker_and_the_resource_tracker_exit_when_the_run_is_killed(tmp_path, state):
    """``kill -9`` of a run: its picture worker (idle, or drawing) and multiprocessing's
    resource tracker must not live on (they hold the run's stdout: ``| tee`` would
    never return)."""
    proc = start_parent(_KILLED_PARENT, [str(Path(__file__).parent), str(tmp_path), state],
                        tmp_path, tmp_path / "ready")
    try:
        worker = int((tmp_path / "worker.pid").read_text())
        tracker = int((tmp_path / "tracker.pid").read_text())
        assert worker != proc.pid and running(worker) and running(tracker)
    except BaseException:
        proc.kill()
        raise
    left = survivors_of_kill(proc, {"worker": worker, "resource tracker": tracker})
    assert not left, f"still running 5 s after the run was killed: {left}"
