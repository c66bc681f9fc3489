"""Worker processes that end with the process that started them.

A ``spawn`` worker of a :class:`concurrent.futures.ProcessPoolExecutor` whose parent
is killed (``kill -9``, a crash) waits for work forever: it holds the write end of its
own job queue, which therefore never reaches its end, and it keeps the parent's stdout
open (``fibredyn run … | tee log`` never returns). :func:`exit_with_parent`, called by
the pool's initializer (the picture worker, :mod:`fibredyn.painter`; a study's
workers, :mod:`fibredyn.study.worker`), ends the worker as soon as its parent is gone;
multiprocessing's resource tracker then exits by itself.
"""

from __future__ import annotations

import multiprocessing
import os
import threading

#: seconds between the checks that the parent is still there
POLL_S = 0.5


def _watch(parent_pid: int, poll_s: float) -> None:
    parent = multiprocessing.parent_process()
    while True:
        if parent is not None:
            parent.join(poll_s)  # returns at once when the parent's end of the pipe closes
            gone = not parent.is_alive()
        else:
            threading.Event().wait(poll_s)
            gone = False
        if gone or os.getppid() != parent_pid:
            os._exit(1)


def exit_with_parent(parent_pid: int, poll_s: float = POLL_S) -> None:
    """End this process (``os._exit(1)``) as soon as the process ``parent_pid`` is gone:
    its end of multiprocessing's parent pipe closes (the sentinel of
    :func:`multiprocessing.parent_process`, at once) or this process is re-parented
    (``os.getppid()``, checked every ``poll_s`` seconds). Starts a daemon thread."""
    threading.Thread(target=_watch, args=(parent_pid, poll_s), daemon=True,
                     name="fibredyn-parent-watch").start()
