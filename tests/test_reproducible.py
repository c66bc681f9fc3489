"""Runs are reproducible from one process to the next: a kernel compiled in the running
process and the same kernel loaded from Numba's cache give the same bits.

(A fast-math licence with reassociation let LLVM order the section sums differently in
the two cases, so the paper's case 2 gave different failure strains in a first and a
second run; the beam kernel now uses none.)

The test of the bits compiles the kernels cold in a subprocess (tens of seconds): it is
``slow`` (the second pytest call of CI). The default suite keeps the guard of its
cause: no kernel of the package has a floating-point licence beyond contraction."""

from __future__ import annotations

import importlib
import os
import pkgutil
import subprocess
import sys

import pytest

import fibredyn

#: bent and stretched fibres of PAN (Table 1): elastic elements, elements that yield,
#: and the section loops of both the bilinear and a piecewise-linear hardening law
SCRIPT = """
import hashlib
import numpy as np
from fibredyn import ElastoPlastic, Model
from fibredyn.elements.beam import BeamForces
from fibredyn.materials import pan_table1
rng = np.random.default_rng(0)
m = Model()
table = ElastoPlastic("table", 20.77, yield_stress=0.25,
                      hardening_table=[(0.0, 0.25), (0.05, 0.32), (0.2, 0.36), (1.0, 0.40)])
for k in range(12):
    s = np.linspace(0.0, 10.0, 11)
    pts = np.stack([s, 0.4 * np.sin(0.3 * s + k), np.full_like(s, 1.5 * k)], 1)
    m.add_fibre(pts, 0.6, pan_table1() if k % 2 else table, element_length=1.0)
b = BeamForces(m, failure=False)
es = b.init_state()
R = np.tile(np.eye(3), (m.n_nodes, 1, 1))
f = np.zeros((m.n_nodes, 6))
h = hashlib.sha256()
for step in range(6):
    x = m.x0 * np.array([1.0 + 0.01 * step, 1.0, 1.0]) + 1e-3 * rng.normal(size=m.x0.shape)
    b.compute(x, R, es, f)
    h.update(f.tobytes())
    h.update(es["eps_p"].tobytes())
print(h.hexdigest(), int(es["yielded"].sum()))
"""


def _run(cache_dir) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


#: the licence the section loops use (fibredyn.elements._beam_kernel): FMA contraction
#: only; reassociation ("reassoc", "fast", True) made compiled and cached kernels differ
ALLOWED_FASTMATH = {"contract"}


def _kernels():
    """Every Numba dispatcher defined in a module of the package: (name, dispatcher)."""
    from numba.core.dispatcher import Dispatcher

    for info in pkgutil.walk_packages(fibredyn.__path__, "fibredyn."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == mod.__name__:
                yield f"{mod.__name__}.{name}", obj


def test_no_kernel_has_a_reassociation_licence():
    kernels = dict(_kernels())
    assert "fibredyn.elements._beam_kernel._section_linear_hardening" in kernels
    assert len(kernels) > 20
    bad = {}
    for name, d in kernels.items():
        fm = d.targetoptions.get("fastmath", False)
        if fm is True or (fm and not set(fm) <= ALLOWED_FASTMATH):
            bad[name] = fm
    assert not bad, f"floating-point licences beyond {ALLOWED_FASTMATH}: {bad}"


@pytest.mark.slow
def test_compiled_and_cached_kernels_give_the_same_bits(tmp_path):
    first = _run(tmp_path)  # compiles into an empty cache
    assert any(tmp_path.rglob("*.nbc")), "nothing was cached"
    second = _run(tmp_path)  # loads the cache
    digest, n_yielded = first.split()
    assert int(n_yielded) > 0  # the plastic section loops ran
    assert first == second
