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
missing while the package folder is writable), it touches all of those files, so
Numba recompiles each kernel once (about 3 minutes on 2 cores), wherever the cache
lives (``NUMBA_CACHE_DIR`` included), and writes the new digest. A read-only
installation changes only by reinstalling, which writes new files anyway: nothing
is done there. It costs ≈ 1 ms per process (16 files read and hashed).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path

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


def digest(package: Path = PACKAGE) -> str:
    """SHA-256 (hex) over the names and contents of :data:`KERNEL_MODULES`."""
    h = hashlib.sha256()
    for rel in KERNEL_MODULES:
        h.update(rel.encode())
        with contextlib.suppress(OSError):
            h.update((package / rel).read_bytes())
    return h.hexdigest()


def refresh(package: Path = PACKAGE, stamp: Path | None = None) -> bool:
    """Invalidate every cached kernel of ``package`` if its kernel sources changed since
    the last call (see the module doc). Returns True when it did."""
    stamp = STAMP if stamp is None and package == PACKAGE else \
        (stamp or package / "__pycache__" / "kernel_sources.sha256")
    now = digest(package)
    try:
        if stamp.read_text(encoding="ascii").strip() == now:
            return False
    except OSError:
        pass
    if not os.access(package, os.W_OK):
        return False
    try:
        for rel in KERNEL_MODULES:
            p = package / rel
            if p.is_file():
                os.utime(p)  # a new modification time: Numba's index no longer matches
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(now + "\n", encoding="ascii")
        os.replace(tmp, stamp)
    except OSError:
        return False
    return True
