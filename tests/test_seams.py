"""Procedures, the case pipeline and the study meet the solver and its parts through
public methods only (issue 13): no module under ``procedures/``, ``study/``, nor
``case.py`` or ``run_folder.py``, reads a ``_private`` attribute of an object of another
module (nor ``contact/_block.py``, the beam contact inside compiled blocks, of
``BeamContact`` and ``NeighbourList``). An AST scan: every ``obj._name`` (one leading underscore) and
``getattr(obj, "_name")`` whose object is not ``self``/``cls`` must name something the
module defines itself (a private helper, method or attribute of its own classes)."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import numpy as np
import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "fibredyn"

#: the modules held to the rule
SCANNED = sorted([*SRC.joinpath("procedures").glob("*.py"), *SRC.joinpath("study").glob("*.py"),
                  SRC / "case.py", SRC / "run_folder.py", SRC / "contact" / "_block.py"])
#: private-looking names that are public interfaces of the standard library
ALLOWED = {("os", "_exit")}
#: private attributes of the standard library's ProcessPoolExecutor that the study's
#: scheduler reads to tell a dead worker (no public API says it)
STDLIB_PRIVATE = {"_executor_manager_thread", "_processes"}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _own_names(tree: ast.AST) -> set[str]:
    """Private names the module defines: functions, classes, methods, assigned names,
    ``self._x`` attributes and class-level fields."""
    own: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            own.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) \
                and isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            own.add(node.attr)
        elif isinstance(node, ast.arg):
            own.add(node.arg)
    return {n for n in own if _private(n)}


def violations(source: str, allowed: frozenset[str] = frozenset()) -> list[str]:
    """``line: expression`` of every read of another module's private attribute (but
    the names in ``allowed``)."""
    tree = ast.parse(source)
    own = _own_names(tree) | allowed
    found = []
    for node in ast.walk(tree):
        obj = attr = None
        if isinstance(node, ast.Attribute) and _private(node.attr):
            obj, attr = node.value, node.attr
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in ("getattr", "setattr", "hasattr") and len(node.args) >= 2 \
                and isinstance(node.args[1], ast.Constant) \
                and isinstance(node.args[1].value, str) and _private(node.args[1].value):
            obj, attr = node.args[0], node.args[1].value
        if obj is None or attr is None:
            continue
        if isinstance(obj, ast.Name) and (obj.id in ("self", "cls") or (obj.id, attr) in ALLOWED):
            continue
        if attr in own or attr in STDLIB_PRIVATE:
            continue
        found.append(f"{node.lineno}: {ast.unparse(node)[:80]}")
    return found


@pytest.mark.parametrize("path", SCANNED, ids=lambda p: str(p.relative_to(SRC)))
def test_no_private_attributes_of_other_modules(path: Path) -> None:
    if not path.is_file():
        pytest.skip(f"{path.name} does not exist")
    bad = violations(path.read_text(encoding="utf-8"))
    assert not bad, (f"{path.relative_to(SRC)} reads private attributes of other modules' "
                     "objects (use or add a public method):\n" + "\n".join(bad))


def test_the_scan_finds_what_it_must() -> None:
    """The checker flags reads of foreign private state and lets the module's own pass."""
    src = textwrap.dedent('''
        import os

        def _helper():
            return 1

        class Mine:
            def __init__(self):
                self._x = 0

            def f(self, other, sim, body):
                other._x            # an attribute this module's class defines: allowed
                _helper()
                os._exit(0)
                sim._compile_constraints()
                return body._c - body._c0, getattr(sim, "_ready"), sim.__class__
    ''')
    bad = violations(src)
    assert sorted(b.split(": ", 1)[1] for b in bad) == \
        sorted(["sim._compile_constraints", "body._c", "body._c0", "getattr(sim, '_ready')"])


def test_constraint_api() -> None:
    """set_motions, translate_nodes and rigid_translation act as documented."""
    from fibredyn import Model, Simulation
    from fibredyn.bc import NodalMotion, RigidBody
    from fibredyn.materials import ElastoPlastic

    model = Model()
    model.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 1.0,
                    ElastoPlastic.elastic(20.77), element_length=2.0)
    last = model.n_nodes - 1
    body = RigidBody([last], prescribed={"x": 0.0, "y": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0,
                                      "rz": 0.0}, displacement={"x": lambda t: 0.01 * t},
                     name="grip")
    end = NodalMotion([0], (0, 1, 2), 0.0, name="end")
    sim = Simulation(model, failure=False, constraints=[end, body])
    np.testing.assert_array_equal(sim.rigid_translation("grip"), np.zeros(3))
    sim.set_motions({"end": lambda t: -0.01 * t})
    assert end.displacement is not None
    sim.run(n_steps=50)
    t = sim.state.t
    assert sim.rigid_translation("grip")[0] == pytest.approx(0.01 * t, rel=1e-9)
    assert sim.state.x[0, 0] == pytest.approx(-0.01 * t, rel=1e-6)
    sim.set_motions({"end": None})
    assert end.displacement is None
    before = sim.state.x.copy()
    sim.translate_nodes(np.array([1, 2]), (0.0, -0.5, 0.0))
    np.testing.assert_array_equal(sim.state.x[[1, 2], 1], before[[1, 2], 1] - 0.5)
    np.testing.assert_array_equal(sim.state.x[[1, 2]][:, [0, 2]], before[[1, 2]][:, [0, 2]])
    with pytest.raises(TypeError, match="grip"):
        sim.set_motions({"grip": None})
    with pytest.raises(KeyError, match="nope"):
        sim.rigid_translation("nope")
