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


def _fake_cache(pkg: Path) -> list[Path]:
    """An index and a data file of every kernel module in the __pycache__ beside it,
    and one file that is not a kernel cache."""
    files = []
    for rel in kc.KERNEL_MODULES:
        src = pkg / rel
        d = src.parent / "__pycache__"
        d.mkdir(exist_ok=True)
        for suffix in ("nbi", "1.nbc"):
            f = d / f"{src.stem}.kernel-10.py311.{suffix}"
            f.write_bytes(b"x")
            files.append(f)
    (pkg / "__pycache__" / "other.cpython-311.pyc").write_bytes(b"x")
    return files


def test_an_edit_of_any_kernel_module_invalidates_all_of_them(tmp_path):
    pkg = _copy(tmp_path)
    files = _fake_cache(pkg)
    assert kc.refresh(pkg)  # no digest yet: every kernel is recompiled once
    stamp = pkg / "__pycache__" / "kernel_sources.sha256"
    assert stamp.read_text().strip() == kc.digest(pkg)
    assert not any(f.exists() for f in files)
    assert (pkg / "__pycache__" / "other.cpython-311.pyc").exists()
    files = _fake_cache(pkg)
    assert not kc.refresh(pkg)  # nothing changed: nothing deleted
    assert all(f.exists() for f in files)
    # an edit of the beam kernel alone: run_steps (in another file) must recompile too
    beam = pkg / "elements" / "_beam_kernel.py"
    beam.write_text(beam.read_text() + "\n# edited\n")
    assert kc.refresh(pkg)
    assert not any(f.exists() for f in files)
    assert stamp.read_text().strip() == kc.digest(pkg)


def test_numba_recompiles_a_kernel_whose_callee_in_another_file_changed(tmp_path):
    """The real thing, in fresh processes: f (a.py) calls g (b.py), both cached. After an
    edit of b.py alone Numba loads f's stale code (it keys f's cache on a.py only);
    after :func:`refresh` f returns the new g."""
    import subprocess
    import sys

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "b.py").write_text("from numba import njit\n\n\n@njit(cache=True)\n"
                              "def g(x):\n    return x + 1\n")
    (pkg / "a.py").write_text("from numba import njit\nfrom b import g\n\n\n"
                              "@njit(cache=True)\ndef f(x):\n    return g(x)\n")
    mods = ("a.py", "b.py")

    def f_of_1() -> int:
        code = f"import sys; sys.path.insert(0, {str(pkg)!r}); import a; print(a.f(1))"
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env=env)
        return int(out.stdout.strip())

    kc.refresh(pkg, modules=mods)
    assert f_of_1() == 2
    (pkg / "b.py").write_text((pkg / "b.py").read_text().replace("x + 1", "x + 2"))
    assert f_of_1() == 2  # stale: what the refresh is for
    assert kc.refresh(pkg, modules=mods)
    assert f_of_1() == 3
    assert not kc.refresh(pkg, modules=mods)


def test_a_read_only_package_is_left_alone(tmp_path, monkeypatch):
    pkg = _copy(tmp_path)
    files = _fake_cache(pkg)
    monkeypatch.setattr(kc.os, "access", lambda path, mode: False)  # as for a non-root user
    assert not kc.refresh(pkg)
    assert all(f.exists() for f in files)
    assert not (pkg / "__pycache__" / "kernel_sources.sha256").exists()


def test_a_digest_that_cannot_be_written_deletes_nothing(tmp_path):
    """Where the digest cannot be saved (here: its folder would be inside a file), no
    cache is deleted: else every import would recompile every kernel."""
    pkg = _copy(tmp_path)
    files = _fake_cache(pkg)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    stamp = blocker / "sub" / "kernel_sources.sha256"
    for _ in range(2):
        assert not kc.refresh(pkg, stamp)
        assert all(f.exists() for f in files)


def test_a_corrupt_digest_is_not_an_import_error(tmp_path):
    pkg = _copy(tmp_path)
    stamp = pkg / "__pycache__" / "kernel_sources.sha256"
    stamp.parent.mkdir()
    stamp.write_bytes(b"\xff\xfe not ascii")
    assert kc.refresh(pkg)  # read as "not the digest": refreshed
    assert stamp.read_text().strip() == kc.digest(pkg)
