"""RunFolder: the one owner of a run folder's file names, its manifest and what a resume
can reuse (issue 13)."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from fibredyn.config import CaseConfig, apply_overrides, dumps_config
from fibredyn.errors import ConfigError
from fibredyn.run_folder import FILES, OVERWRITE_PATTERNS, Manifest, RunFolder

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "fibredyn"


def test_every_file_name_is_documented():
    text = (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"`([^`]+)`", text))
    missing = sorted(n for n in FILES.values() if n not in documented)
    assert not missing, f"not in docs/outputs.md: {missing}"


def test_file_names_live_in_run_folder_only():
    """No other module of the pipeline, the CLI or the study spells a run file's name."""
    names = set(FILES.values())
    offenders = []
    for path in [SRC / "case.py", SRC / "cli.py", *sorted((SRC / "study").glob("*.py"))]:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and node.value in names:
                offenders.append(f"{path.relative_to(SRC)}:{node.lineno}: {node.value!r}")
    assert not offenders, "\n".join(offenders)


def test_overwrite_removes_what_a_run_writes(tmp_path):
    folder = RunFolder(tmp_path)
    for name in (*FILES.values(), "fields_0003.vtu", "network_views_initial.png"):
        (tmp_path / name).write_text("x")
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "extra.dat").write_text("listed")
    (tmp_path / "manifest.json").write_text(json.dumps({"files": ["extra.dat", "../up"]}))
    names = folder.overwrite_names()
    assert set(FILES.values()) | {"fields_0003.vtu", "network_views_initial.png",
                                  "extra.dat"} == names
    assert "notes.txt" not in names and OVERWRITE_PATTERNS


def test_manifest_and_finished(tmp_path):
    cfg = CaseConfig.smoke()
    folder = RunFolder.prepare(tmp_path / "run")
    assert not folder.is_run() and folder.manifest() == {} and not folder.finished()
    man = Manifest(folder, cfg, "run")
    man.write()
    assert folder.is_run() and folder.manifest()["status"] == "running"
    assert not folder.finished()
    man.finish({"total": 1.0}, {"config": folder.file("config")})
    assert folder.manifest()["files"] == ["config.toml", "manifest.json"]
    assert not folder.finished()  # no summary.json yet
    folder.file("summary").write_text("{}")
    assert folder.finished()
    man.fail(KeyboardInterrupt(), {}, {})
    assert folder.manifest()["status"] == "interrupted" and not folder.finished()


def test_prepare_refuses_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        RunFolder.prepare(tmp_path / "f")


def test_resume_state(tmp_path):
    cfg = CaseConfig.smoke()
    folder = RunFolder.prepare(tmp_path)
    assert folder.resume_state(cfg).kind == "none"
    folder.file("config").write_text(dumps_config(cfg))
    man = Manifest(folder, cfg, "run")
    man.write()
    assert folder.resume_state(cfg).kind == "none"
    man.stage("deposit", 1.0)
    for key in ("network", "network_initial"):
        folder.file(key).write_text("x")
    st = folder.resume_state(cfg)
    assert st.kind == "deposited" and st.same_test
    other_test = apply_overrides(cfg, {"test.max_strain": 0.2})
    st = folder.resume_state(other_test)
    assert st.kind == "deposited" and not st.same_test
    with pytest.raises(ConfigError, match="network.n_fibres"):
        folder.resume_state(apply_overrides(cfg, {"network.n_fibres": 5}))
    assert folder.checkpoint_rows() is None
    folder.file("test_checkpoint").write_text("not a checkpoint")
    assert folder.checkpoint_rows() is None
    folder.remove_checkpoint()
    assert not folder.has("test_checkpoint")


def test_a_folder_of_the_version_before_friction_moments_resumes_with_every_moment(tmp_path):
    """A run folder's config.toml lists every value; one written before
    ``contact.friction_moments`` existed ran with every friction moment, and a resume
    must continue with those physics, not with today's default."""
    text = dumps_config(CaseConfig())
    assert "\nfriction_moments = " in text
    folder = RunFolder(tmp_path)
    folder.file("config").write_text(text, encoding="utf-8")
    assert folder.saved_config().contact.friction_moments == "torsion"
    old = "\n".join(ln for ln in text.splitlines() if not ln.startswith("friction_moments"))
    folder.file("config").write_text(old, encoding="utf-8")
    assert folder.saved_config().contact.friction_moments == "full"
