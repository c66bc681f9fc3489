"""Beam kernel of two source trees, interleaved in one process (docs/performance.md
"The beam element in registers").

A shared machine moves a run's speed by ±30 % from one minute to the next, so two
versions of the element kernel are timed here in the same process, block after block,
on the same model and state: the paper's case 2 network (447 elements, 36 section
points), elastic (a stretch of 1e-5, no rotation) and elasto-plastic (5 % stretch with
a bending ripple and random nodal rotations of 0.05 rad: every element yielded), one
thread, CPU time per kernel call. Each tree's ``fibredyn/rotations.py`` and
``fibredyn/elements/_beam_kernel.py`` are copied into a private package, so both are
compiled (and cached) side by side; the arrays come from the installed fibredyn. The
outputs of the two trees are compared bit for bit.

Run: ``python bench/bench_beam_kernel_ab.py --trees OLD/src NEW/src [--network FILE]``
(``git worktree add /tmp/old HEAD~1`` makes an old tree; ``FILE`` is a deposited
network.npz, default: case 2 generated and deposited here, ≈ 20 s).
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import inspect
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from fibredyn.config import CaseConfig
from fibredyn.elements.beam import BeamForces
from fibredyn.model import Model


def load_tree(src: Path, name: str, root: Path):
    """The beam kernel module of the fibredyn tree ``src``, as package ``name``."""
    pkg = root / name
    (pkg / "elements").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "elements" / "__init__.py").write_text("")
    shutil.copy(src / "fibredyn" / "rotations.py", pkg / "rotations.py")
    shutil.copy(src / "fibredyn" / "elements" / "_beam_kernel.py",
                pkg / "elements" / "_beam_kernel.py")
    return importlib.import_module(f"{name}.elements._beam_kernel")


def kernel_call(kern, bf: BeamForces, es: dict, x: np.ndarray, R: np.ndarray,
                f: np.ndarray):
    """(function, arguments) of one kernel call; trees before the scalar element take a
    (C, 4, 3, 3) scratch ``w2`` after ``w1``."""
    chunked = bf.n_chunks > 1 or bf.conn.shape[0] >= getattr(kern, "GUFUNC_MIN_ELEMENTS", 10**9)
    fn = kern.beam_internal_forces if chunked else kern.beam_internal_forces_serial
    (conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, scratch, sums,
     failure, active) = bf.kernel_arrays(es)
    names = list(inspect.signature(fn.py_func).parameters)
    extra = (np.zeros((bf.n_chunks, 4, 3, 3)),) if "w2" in names else ()
    return fn, (x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw,
                es["eps_p"], es["alpha"], es["yielded"], active, failure, es["f_el"],
                es["el_out"], scratch, *extra, sums, f)


def states(network, bf: BeamForces):
    """(label, x, R) of the elastic and the elasto-plastic state."""
    x0 = np.ascontiguousarray(network.points, dtype=np.float64)
    n = x0.shape[0]
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(np.random.default_rng(1).normal(0, 0.05, (n, 3))).as_matrix()
    xe = x0.copy()
    xe[:, 0] *= 1 + 1e-5
    xp = x0.copy()
    xp[:, 0] *= 1.05
    xp[:, 2] += 0.01 * np.sin(xp[:, 0] / 5.0)
    return [("elastic", xe, np.tile(np.eye(3), (n, 1, 1))), ("elasto-plastic", xp, rot)]


def interleaved(call, n_variants: int, blocks: int, calls: int):
    """(same bits, µs per call per variant) of ``n_variants`` kernel calls timed block
    after block: ``call(k)`` gives variant k's ``(fn, args, outputs)`` on a fresh state
    (``outputs``: arrays ``fn`` writes). Each variant runs three times first and its
    outputs and return value are compared with variant 0's; then ``blocks`` rounds of
    ``calls`` calls per variant, alternated, CPU time."""
    outs = []
    for k in range(n_variants):
        fn, args, arrays = call(k)
        for _ in range(3):
            r = fn(*args)
        outs.append(([np.copy(u) for u in arrays], r))
    same = all(len(o[0]) == len(outs[0][0]) and o[1] == outs[0][1]
               and all(np.array_equal(u, v) for u, v in zip(o[0], outs[0][0], strict=True))
               for o in outs[1:])
    t_us: list[list[float]] = [[] for _ in range(n_variants)]
    for _ in range(blocks):
        for k in range(n_variants):
            fn, args, _ = call(k)
            fn(*args)
            t0 = time.process_time()
            for _ in range(calls):
                fn(*args)
            t_us[k].append((time.process_time() - t0) / calls * 1e6)
    return same, t_us


def parse_timing_args(ap: argparse.ArgumentParser, calls: int, blocks: int, what: str):
    """Add ``--network``, ``--calls``, ``--blocks`` to ``ap``, parse, set one Numba
    thread; returns (args, network, BeamForces) (:func:`case2_beams`)."""
    ap.add_argument("--network", help="a deposited network.npz (default: case 2)")
    ap.add_argument("--calls", type=int, default=calls, help="kernel calls per block")
    ap.add_argument("--blocks", type=int, default=blocks, help=f"blocks per {what}")
    a = ap.parse_args()
    numba.set_num_threads(1)
    return (a, *case2_beams(a.network))


def case2_beams(network: str | None) -> tuple:
    """(network, BeamForces) of a deposited network.npz, or of case 2 generated and
    deposited here (``network`` None)."""
    cfg = CaseConfig()
    if network:
        from fibredyn.io.network_file import load_network

        net = load_network(network)
    else:
        from fibredyn.procedures.deposit import deposit

        net = deposit(cfg.generate_network(), cfg.to_materials(),
                      cfg.to_deposition_options()).network
    return net, BeamForces(Model.from_network(net, cfg.to_materials()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trees", nargs=2, required=True, metavar=("OLD", "NEW"),
                    help="two src/ folders holding fibredyn/")
    a, net, bf = parse_timing_args(ap, 1000, 7, "tree and state")
    root = Path(tempfile.mkdtemp(prefix="beam_ab_"))
    sys.path.insert(0, str(root))
    kerns = [load_tree(Path(t).resolve(), f"fd_tree{i}", root) for i, t in enumerate(a.trees)]
    print(f"# {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, {platform.node()}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}; {bf.conn.shape[0]} elements, {bf.qw.size} section "
          f"points, one thread, {a.blocks} × {a.calls} calls per tree, interleaved")
    for label, x, R in states(net, bf):
        def call(k, x=x, R=R):
            es = bf.init_state()
            f = np.zeros((x.shape[0], 6))
            fn, args = kernel_call(kerns[k], bf, es, x, R, f)
            return fn, args, (f, es["el_out"], es["eps_p"])

        same, t_us = interleaved(call, 2, a.blocks, a.calls)
        old, new = np.array(t_us[0]), np.array(t_us[1])
        ratios = old / new
        print(f"{label}: old {np.median(old):.1f} µs/call ({old.min():.1f}–{old.max():.1f}), "
              f"new {np.median(new):.1f} ({new.min():.1f}–{new.max():.1f}); old/new per "
              f"block median {np.median(ratios):.2f} ({ratios.min():.2f}–{ratios.max():.2f}); "
              f"new {bf.conn.shape[0] / np.median(new):.2f} M element-steps/s; "
              f"outputs {'bit-identical' if same else 'DIFFER'}")


if __name__ == "__main__":
    main()
