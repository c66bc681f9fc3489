"""The package's module-level imports form no circle (issue 13), and the study
commands are ordinary commands of the one CLI."""

from __future__ import annotations

import ast
import types
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "fibredyn"


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, name: str, modules: set[str]) -> set[str]:
    """fibredyn modules imported at module level (not inside functions); ``from p import
    m`` of a submodule m depends on p.m only (p is the package being imported anyway)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("fibredyn")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("fibredyn"):
                continue
            subs = {f"{mod}.{a.name}" for a in node.names}
            out |= subs if subs <= modules else subs | {mod}
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        graph[name] = {m for m in _imports(path, name, set(files)) if m in files and m != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    found, state, stack = [], {}, []

    def visit(n: str) -> None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                found.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)
    return found


def test_no_import_circle_between_the_verification_modules():
    """The case modules of the verify package use the harness, the set-ups and the
    references, never each other or the package that lists them."""
    graph = _graph()
    shared = {"fibredyn.verify.harness", "fibredyn.verify.setups", "fibredyn.verify.references"}
    cases = {m for m in graph if m.startswith("fibredyn.verify.")} - shared
    assert cases == {f"fibredyn.verify.{m}" for m in
                     ("beams", "plasticity", "contact", "friction", "bonds", "adhesion")}
    for m in cases | shared:
        inside = {d for d in graph[m] if d.startswith("fibredyn.verify")}
        assert inside <= shared, (m, inside)
    assert "fibredyn.verify.harness" in graph["fibredyn.verify.contact"]
    assert cases <= graph["fibredyn.verify"]
    cycles = [c for c in _cycles(graph) if any(m.startswith("fibredyn.verify") for m in c)]
    assert not cycles, cycles


def test_study_package_has_no_circle():
    cycles = [c for c in _cycles(_graph()) if any(m.startswith("fibredyn.study") for m in c)]
    assert not cycles, cycles


def test_sweep_and_report_are_commands_of_the_one_cli():
    from fibredyn import cli

    assert {"sweep", "report"} <= set(cli.COMMANDS)
    assert "importlib" not in (SRC / "cli.py").read_text(encoding="utf-8")


def test_public_api_resolves_lazily():
    """Every public name of the package and of fibredyn.study loads, is listed, and is
    no submodule that shadows it, whatever was imported before; submodules load too."""
    import importlib
    import pkgutil

    import pytest

    import fibredyn
    import fibredyn.study as study

    for info in pkgutil.walk_packages(fibredyn.__path__, "fibredyn."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)  # every submodule first
    for mod in (fibredyn, study):
        assert set(mod._EXPORTS) <= set(mod.__all__), mod.__name__
        for name in sorted(set(mod.__all__) - {"__version__"}):
            value = getattr(mod, name)
            assert value is not None and not isinstance(value, types.ModuleType), name
    assert fibredyn.solver.Simulation is fibredyn.Simulation  # a submodule on first use
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        fibredyn.nonexistent  # noqa: B018
