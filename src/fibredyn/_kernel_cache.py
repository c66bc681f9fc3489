"""Numba's on-disk cache kept true to the kernels' sources.

Numba invalidates a cached kernel only when the file that defines it changes (its
modification time and size; "Cache invalidation fails to recognize changes in symbols
defined in a different file", Numba's notes on caching). A kernel that calls kernels of
another file (``run_steps`` calls the beam, contact and plane kernels) keeps their
compiled code in its own cache entry, so after an edit of ``elements/_beam_kernel.py``
alone a process would load the old element code inside ``run_steps`` with the new
arrays around it: wrong results or a corrupted heap.

:func:`refresh` (run by ``import fibredyn``, before any kernel module loads) keeps a
SHA-256 of the sources of every module that defines kernels (:data:`KERNEL_MODULES`) in
``fibredyn/__pycache__/kernel_sources.sha256``. When it differs from the sources (or is
missing while the package folder is writable), it deletes the cached kernels of all
of those files (their ``.nbi`` index and ``.nbc`` data files in every folder Numba
caches them in: the ``__pycache__`` beside the source, ``NUMBA_CACHE_DIR``, the
user-wide cache), so Numba recompiles each kernel once (about 3 minutes on 2 cores),
and writes the new digest (first: where it cannot be written, nothing is deleted).
Touching the sources, as an earlier version did, is not enough: Numba 0.68 stamps an
index with a hash of the source's contents, not its modification time (tested). A
package folder this process cannot write is left alone: a reinstall writes new files
anyway, but a read-only checkout that someone else updates (``git pull``) with a
``NUMBA_CACHE_DIR`` of its users is not covered; clear that cache after an update. Nor
is an edit made while a process runs (a notebook that imported ``fibredyn`` before
it): restart it. It costs ≈ 1.5 ms per process (15 files read and hashed).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parent

#: the modules that define ``@njit`` kernels, relative to the package (a test checks
#: that the list is complete)
KERNEL_MODULES = (
    "_integrator_kernels.py", "contact/_adhesion.py", "contact/_block.py",
    "contact/_bonds.py", "contact/_forces.py", "contact/broadphase.py",
    "contact/narrowphase.py", "elements/_beam_kernel.py", "elements/_plasticity.py",
    "model.py", "network/stats.py", "nodal_forces.py", "procedures/_near.py",
    "procedures/_xz_grid.py", "rotations.py",
)

#: the digest's file, beside Numba's own cache files of the package's top level
STAMP = PACKAGE / "__pycache__" / "kernel_sources.sha256"


def digest(package: Path = PACKAGE, modules: tuple[str, ...] = KERNEL_MODULES) -> str:
    """SHA-256 (hex) over the names and contents of ``modules`` (:data:`KERNEL_MODULES`)."""
    h = hashlib.sha256()
    for rel in modules:
        h.update(rel.encode())
        with contextlib.suppress(OSError):
            h.update((package / rel).read_bytes())
    return h.hexdigest()


def cache_dirs(source: Path, every: bool = False) -> list[Path]:
    """The folders Numba may cache the kernels of the file ``source`` in (existing or
    not; Numba's locators, numba.core.caching): ``NUMBA_CACHE_DIR``'s folder for the
    source's directory where that variable is set, else the ``__pycache__`` beside the
    source and the user-wide cache's folder. ``every``: all of them, whatever is set
    (for deleting)."""
    folder = os.path.dirname(os.path.abspath(source))
    sub = f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}"
    user = os.environ.get("NUMBA_CACHE_DIR", "")
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                             ".cache")
    mine = [Path(folder) / "__pycache__", Path(home) / "numba" / sub]
    theirs = ([Path(user) / sub, Path(user) / os.path.splitdrive(folder)[1].lstrip(os.sep)]
              if user else [])
    if every:
        return mine + theirs
    return theirs or mine


def _clear(package: Path, modules: tuple[str, ...]) -> None:
    """Delete the cached kernels (index and data files) of every module of ``modules``."""
    for rel in modules:
        src = package / rel
        for d in cache_dirs(src, every=True):
            if d.is_dir():
                for f in d.glob(f"{src.stem}.*.nb[ic]"):
                    f.unlink()


def refresh(package: Path = PACKAGE, stamp: Path | None = None,
            modules: tuple[str, ...] = KERNEL_MODULES) -> bool:
    """Invalidate every cached kernel of ``modules`` (:data:`KERNEL_MODULES`) of
    ``package`` if their sources changed since the last call (see the module doc).
    Returns True when it did."""
    stamp = STAMP if stamp is None and package == PACKAGE else \
        (stamp or package / "__pycache__" / "kernel_sources.sha256")
    now = digest(package, modules)
    try:
        if stamp.read_text(encoding="ascii").strip() == now:
            return False
    except (OSError, ValueError):  # missing, unreadable or not ASCII: not the digest
        pass
    if not os.access(package, os.W_OK):
        return False
    # the new digest is written first: where it cannot be (a __pycache__ of another
    # owner, a full disk) nothing is touched, or every import would recompile
    tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp.write_text(now + "\n", encoding="ascii")
    except OSError:
        return False
    try:
        _clear(package, modules)
        os.replace(tmp, stamp)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
        return False
    return True


# ----------------------------------------------------------------------- cold or warm
def _index_cold(disp: Any) -> bool:
    """Whether the cache of Numba dispatcher ``disp`` has no entry this process can load:
    its index file (``<module>.<function>-<line>.py3XY.nbi`` in the folder its locator
    chose: ``NUMBA_CACHE_DIR``, the ``__pycache__`` next to the source or the user-wide
    cache) is missing, from another Numba version or older than the source (Numba's own
    ``_load_index`` returns ``{}`` then), or holds only entries of another CPU, other
    bytecode or whose data file is gone. Raises on a Numba whose internals differ."""
    from numba.core.registry import cpu_target

    cache = disp._cache
    index = cache._cache_file._load_index()
    if not index:
        return True
    magic = cpu_target.target_context.codegen().magic_tuple()
    code = hashlib.sha256(disp.py_func.__code__.co_code).hexdigest()
    return not any(key[1] == magic and key[2][0] == code
                   and os.path.isfile(os.path.join(cache.cache_path, name))
                   for key, name in index.items())


def _index_files_missing() -> bool:
    """Fallback of :func:`cold` that imports nothing: no index file of
    ``run_steps`` for this Python in the folders Numba caches it in."""
    src = PACKAGE / "_integrator_kernels.py"
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}"
    pattern = f"_integrator_kernels.run_steps-*.{tag}*.nbi"
    return not any(any(d.glob(pattern)) for d in cache_dirs(src) if d.is_dir())


def cold() -> bool:
    """Whether the next simulation step compiles the Numba kernels (minutes on a new
    machine) because Numba's cache holds no compiled ``run_steps``
    (:mod:`fibredyn._integrator_kernels`, the step loop every deposition and test runs)
    for this machine. Asks the dispatcher's own cache (:func:`_index_cold`), else looks
    for its index file (:func:`_index_files_missing`); compiles nothing. False under
    ``NUMBA_DISABLE_JIT`` (nothing is compiled)."""
    try:
        from fibredyn import _integrator_kernels as kernels

        disp = kernels.run_steps
        if not hasattr(disp, "py_func"):  # NUMBA_DISABLE_JIT: a plain function
            return False
        return _index_cold(disp)
    except Exception:  # noqa: BLE001 - another Numba: look for the file instead
        return _index_files_missing()
