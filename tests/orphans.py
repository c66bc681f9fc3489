"""Helpers of the tests that kill a parent process and check that its workers end with
it (test_painter.py: the picture worker; test_study.py: a sweep's pool workers)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def running(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie waiting for its reaper does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def start_parent(script: str, args: list[str], tmp_path: Path,
                 ready: Path) -> subprocess.Popen:
    """``python -c script *args``, its stderr to a file (not a pipe: the processes left
    behind would hold it), once ``ready`` exists (fails if it exits first or after
    120 s)."""
    err = tmp_path / "stderr.txt"
    with err.open("w") as err_file:
        proc = subprocess.Popen([sys.executable, "-c", script, *args],
                                stdout=subprocess.DEVNULL, stderr=err_file)
    t_end = time.monotonic() + 120
    try:
        while not ready.exists():
            assert proc.poll() is None, err.read_text()[-2000:]
            assert time.monotonic() < t_end, f"the parent never wrote {ready.name}"
            time.sleep(0.05)
        time.sleep(0.2)  # the file is complete
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    return proc


def survivors_of_kill(proc: subprocess.Popen, pids: dict[str, int],
                      grace_s: float = 5.0) -> dict[str, int]:
    """SIGKILL ``proc``; the processes of ``pids`` (name → pid) still running
    ``grace_s`` later, which are then killed (not left behind for the next test)."""
    proc.kill()
    proc.wait()
    t_end = time.monotonic() + grace_s
    while any(running(p) for p in pids.values()) and time.monotonic() < t_end:
        time.sleep(0.05)
    left = {name: pid for name, pid in pids.items() if running(pid)}
    for pid in left.values():
        os.kill(pid, signal.SIGKILL)
    return left
