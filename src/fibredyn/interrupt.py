"""Ctrl-C that is never lost.

Python delivers SIGINT as a :class:`KeyboardInterrupt` raised wherever the main thread
happens to be. Inside a callback from C (Numba's compiler writes its on-disk cache from
an LLVM callback, so a first run is full of them) the exception is *unraisable*: Python
prints "Exception ignored ..." and the program goes on as if nothing had happened.

:func:`install` (used by the command line) makes the interrupt sticky: the SIGINT
handler records the request before it raises, an unraisable ``KeyboardInterrupt`` is
silenced, and :func:`check` — called by :meth:`fibredyn.solver.Simulation.run` between
steps and by the pipelines between stages — raises it again at the next safe point.

An interrupt that lands inside the constructor of an llvmlite object (Numba compiling
or loading a kernel) leaves it half built; its ``__del__`` then fails when the object is
collected, often at interpreter shutdown, and Python prints that as "Exception
ignored ... Traceback". Once an interrupt has been received, such errors from
llvmlite's and Numba's own files are a consequence of it, not a fault, and are
silenced too; any other unraisable error still reaches the previous hook.
"""
from __future__ import annotations

import signal
import sys
from typing import Any

_requested = False
_installed = False
_received = False  # an interrupt arrived in this process (reset() keeps it)
_CONSEQUENCE_OF = ("llvmlite", "numba")  # packages whose half-built objects may fail


def requested() -> bool:
    """True once Ctrl-C was pressed after :func:`install` (until :func:`reset`)."""
    return _requested


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if an interrupt was requested and swallowed."""
    if _requested:
        raise KeyboardInterrupt


def reset() -> None:
    """Forget a recorded request (after the command has reported it)."""
    global _requested
    _requested = False


def _on_sigint(signum: int, frame: Any) -> None:
    global _requested, _received
    _requested = _received = True
    raise KeyboardInterrupt


def _raised_in(tb: Any, packages: tuple[str, ...]) -> bool:
    """True if the innermost frame of traceback ``tb`` is in one of ``packages``."""
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    parts = tb.tb_frame.f_code.co_filename.replace("\\", "/").split("/")
    return any(p in parts for p in packages)


def _unraisable(hook: Any) -> Any:
    def quiet(info: Any) -> None:
        if isinstance(info.exc_value, KeyboardInterrupt):
            return  # recorded by _on_sigint; check() raises it at the next safe point
        if _received and _raised_in(info.exc_traceback, _CONSEQUENCE_OF):
            return  # an object the interrupt left half built (see the module docstring)
        hook(info)

    return quiet


def install() -> None:
    """Make Ctrl-C sticky in this process (main thread only; idempotent)."""
    global _installed
    if _installed:
        return
    try:
        signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread: leave Python's default
        return
    sys.unraisablehook = _unraisable(sys.unraisablehook)
    _installed = True
