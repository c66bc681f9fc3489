"""Helpers of the Ctrl-C tests (test_cli.py, test_study.py): start a command so that
it receives SIGINT, wait for it to reach a point, interrupt it and time its exit."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable


def default_sigint() -> None:
    """Popen preexec_fn: a test run in the background inherits an ignored SIGINT; the
    command under test must get Ctrl-C as a terminal gives it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for(cond: Callable[[], bool], proc: subprocess.Popen, timeout: float,
             what: str) -> None:
    """Poll ``cond`` until true; fail if ``proc`` exits first or ``timeout`` passes."""
    t_end = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"exited early ({proc.returncode}): {err[-2000:]}")
        if time.monotonic() > t_end:
            proc.kill()
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def interrupt(proc: subprocess.Popen, limit: float = 5.0) -> tuple[int, float, str]:
    """SIGINT, then (exit code, seconds to exit, stderr); kills the process and fails
    when it is still running ``limit`` seconds later."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        msg = f"still running {limit} s after Ctrl-C; stderr: {err[-2000:]}"
        raise AssertionError(msg) from None
    return proc.returncode, time.monotonic() - t0, err
