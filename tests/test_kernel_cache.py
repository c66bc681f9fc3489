"""Numba's cache follows the kernels' sources across files (fibredyn._kernel_cache)."""
from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

from fibredyn import _kernel_cache as kc


def test_the_list_holds_every_module_that_defines_kernels():
    found = sorted(p.relative_to(kc.PACKAGE).as_posix() for p in kc.PACKAGE.rglob("*.py")
                   if re.search(r"^@njit", p.read_text(encoding="utf-8"), re.M))
    assert found == sorted(kc.KERNEL_MODULES)


def _copy(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkg"
    for rel in kc.KERNEL_MODULES:
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(kc.PACKAGE / rel, pkg / rel)
    return pkg


def test_an_edit_of_any_kernel_module_invalidates_all_of_them(tmp_path):
    pkg = _copy(tmp_path)
    assert kc.refresh(pkg)  # no digest yet: every kernel is recompiled once
    stamp = pkg / "__pycache__" / "kernel_sources.sha256"
    assert stamp.read_text().strip() == kc.digest(pkg)
    old = 1_000_000.0
    for rel in kc.KERNEL_MODULES:
        os.utime(pkg / rel, (old, old))
    assert not kc.refresh(pkg)  # nothing changed: nothing touched
    assert all((pkg / rel).stat().st_mtime == old for rel in kc.KERNEL_MODULES)
    # an edit of the beam kernel alone: run_steps (in another file) must recompile too
    beam = pkg / "elements" / "_beam_kernel.py"
    beam.write_text(beam.read_text() + "\n# edited\n")
    os.utime(beam, (old, old))
    assert kc.refresh(pkg)
    assert (pkg / "_integrator_kernels.py").stat().st_mtime > old
    assert stamp.read_text().strip() == kc.digest(pkg)


def test_a_read_only_package_is_left_alone(tmp_path, monkeypatch):
    pkg = _copy(tmp_path)
    old = 1_000_000.0
    for rel in kc.KERNEL_MODULES:
        os.utime(pkg / rel, (old, old))
    monkeypatch.setattr(kc.os, "access", lambda path, mode: False)  # as for a non-root user
    assert not kc.refresh(pkg)
    assert all((pkg / rel).stat().st_mtime == old for rel in kc.KERNEL_MODULES)
    assert not (pkg / "__pycache__").exists()


def test_a_digest_that_cannot_be_written_touches_nothing(tmp_path):
    """Where the digest cannot be saved (here: its folder would be inside a file), the
    sources are not touched: else every import would recompile every kernel."""
    pkg = _copy(tmp_path)
    old = 1_000_000.0
    for rel in kc.KERNEL_MODULES:
        os.utime(pkg / rel, (old, old))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    stamp = blocker / "sub" / "kernel_sources.sha256"
    for _ in range(2):
        assert not kc.refresh(pkg, stamp)
        assert all((pkg / rel).stat().st_mtime == old for rel in kc.KERNEL_MODULES)


def test_a_corrupt_digest_is_not_an_import_error(tmp_path):
    pkg = _copy(tmp_path)
    stamp = pkg / "__pycache__" / "kernel_sources.sha256"
    stamp.parent.mkdir()
    stamp.write_bytes(b"\xff\xfe not ascii")
    assert kc.refresh(pkg)  # read as "not the digest": refreshed
    assert stamp.read_text().strip() == kc.digest(pkg)
