"""Benchmark of the beam element kernel and of the explicit time loop (issue 2).

Prints element-steps per second for elastic and elasto-plastic models of 10,000 and
100,000 elements on one thread and on all cores, memory per element, Numba compile
time (first call, from a cold cache it is the real compile; later runs load the cache),
and the fixed cross-code case: 50 straight fibres × 100 elements of 1 µm (r = 0.3 µm,
E = 20.77 GPa, ρ = 1180 kg/m³), random directions in a plane, one end clamped, the
other pulled along the fibre at 1 m/s, elastic — element-steps per second of the
whole time loop (``Simulation.run``: compiled blocks of steps, ``run_steps``).

Run: ``python bench/bench_elements.py [--quick]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numba
import numpy as np

from fibredyn.bc import Fixed, NodalMotion
from fibredyn.elements.beam import BeamForces
from fibredyn.materials import ElastoPlastic, pan_table1
from fibredyn.model import Model
from fibredyn.solver import CentralDifference, Simulation


def random_fibres(n_fibres: int, n_el: int, material, seed: int = 0, planar: bool = True):
    rng = np.random.default_rng(seed)
    m = Model()
    for _ in range(n_fibres):
        a = rng.uniform(0, 100, 3)
        th = rng.uniform(0, np.pi)
        d = np.array([np.cos(th), 0.0, np.sin(th)]) if planar else rng.standard_normal(3)
        d /= np.linalg.norm(d)
        m.add_fibre(np.array([a, a + n_el * d]), 0.6, material, element_length=1.0)
    return m


def kernel_rate(model: Model, plastic: bool, threads: int, repeats: int) -> float:
    """Element-steps per second of ``BeamForces.compute`` (kernel + assembly).

    Elasto-plastic: every fibre is stretched 5 % along its axis (all section points
    yield), then 1e-5 more before each timed call, so that every point flows
    plastically at every call — the costly path, not a frozen plastic state.
    The best of three blocks of ``repeats`` calls is reported (timeit's rule: the
    fastest block is the one least disturbed by other jobs on a shared machine)."""
    numba.set_num_threads(threads)
    b = BeamForces(model, failure=False)
    es = b.init_state()
    anchor = np.empty_like(model.x0)
    for f in range(model.n_fibres):
        a, c = model.fibre_nodes[f], model.fibre_nodes[f + 1]
        anchor[a:c] = model.x0[a]
    span = model.x0 - anchor
    R = np.tile(np.eye(3), (model.n_nodes, 1, 1))
    f = np.zeros((model.n_nodes, 6))
    stretch = 1.05 if plastic else 1.0
    x = anchor + stretch * span
    b.compute(x, R, es, f)
    best = np.inf
    k = 0
    for _block in range(3):
        elapsed = 0.0
        for _ in range(repeats):
            k += 1
            if plastic:
                x = anchor + (stretch + 1e-5 * k) * span
            t = time.perf_counter()
            b.compute(x, R, es, f)
            elapsed += time.perf_counter() - t
        best = min(best, elapsed)
    return model.n_elements * repeats / best


def fixed_case(threads: int, t_end: float) -> tuple[float, int, float]:
    numba.set_num_threads(threads)
    mat = ElastoPlastic.elastic(20.77, density=1.18e-6)
    m = random_fibres(50, 100, mat, seed=1)
    cons = []
    for f in range(50):
        a, b = int(m.fibre_nodes[f]), int(m.fibre_nodes[f + 1] - 1)
        d = m.x0[b] - m.x0[a]
        d /= np.linalg.norm(d)
        cons.append(Fixed([a], name=f"clamp{f}"))
        for k in range(3):
            cons.append(NodalMotion([b], dofs=k, velocity=float(d[k]) * 1.0, name=f"pull{f}_{k}"))
    sim = Simulation(m, CentralDifference(), constraints=cons, history_every=1000,
                     threads=threads)
    sim.run(n_steps=10)
    n0 = sim.state.step
    t = time.perf_counter()
    sim.run(t_end=t_end)
    wall = time.perf_counter() - t
    steps = sim.state.step - n0
    return m.n_elements * steps / wall, steps, wall


def node_bytes(sim: Simulation) -> float:
    """Bytes per node of every array of ``sim`` and of its state whose first axis runs
    over the nodes (positions, velocities, rotations, forces, masses, masks, scratch)."""
    n = sim.model.n_nodes
    arrays = [*vars(sim).values(), *vars(sim.state).values()]
    total = sum(a.nbytes for a in arrays
                if isinstance(a, np.ndarray) and a.ndim >= 1 and a.shape[0] == n)
    return total / n


# the paper's Table 1 (bilinear), and a 4-point hardening table (the general path)
MATERIALS = [
    ("elastic", pan_table1(), False),
    ("elasto-plastic, bilinear (Table 1)", pan_table1(), True),
    ("elasto-plastic, 4-point table", ElastoPlastic(
        "table", 20.77, yield_stress=0.2,
        hardening_table=[(0.0, 0.2), (0.05, 0.35), (0.2, 0.45), (0.7, 0.5)]), True),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10k elements only, fewer repeats")
    args = ap.parse_args()
    ncores = numba.config.NUMBA_NUM_THREADS
    print(f"# fibredyn element benchmark — {datetime.date.today()} — {platform.platform()}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numba {numba.__version__}")
    t = time.perf_counter()
    m_small = random_fibres(2, 10, pan_table1())
    kernel_rate(m_small, False, 1, 1)
    print(f"first call of the beam kernel (serial twin; compile or cache load): "
          f"{time.perf_counter() - t:.2f} s")
    sizes = [10_000] if args.quick else [10_000, 100_000]
    print("| elements | material | threads | M element-steps/s |")
    print("|---:|---|---:|---:|")
    for n in sizes:
        for label, mat, plastic in MATERIALS:
            model = random_fibres(n // 100, 100, mat, planar=False)
            for th in sorted({1, ncores}):
                rate = kernel_rate(model, plastic, th, 20 if n <= 10_000 else 8)
                print(f"| {model.n_elements} | {label} | {th} | {rate / 1e6:.2f} |")
    b = BeamForces(random_fibres(10, 100, pan_table1()))
    es = b.init_state()
    per_el = sum(a.nbytes for a in es.values()) / b.conn.shape[0]
    per_el += (b.e0.nbytes + b.L0.nbytes + b.radius.nbytes + b.mat.nbytes + b.conn.nbytes) / b.conn.shape[0]
    per_node = node_bytes(Simulation(random_fibres(10, 100, pan_table1()),
                                     CentralDifference()))
    print(f"memory: {per_el:.0f} B per element (section state {b.qw.size} points) "
          f"+ {per_node:.0f} B per node (every (N, …) array of the simulation and its state)")
    for th in sorted({1, ncores}):
        rate, steps, wall = fixed_case(th, 0.3 if args.quick else 1.0)
        print(f"fixed case 50 × 100 elements, elastic, {th} thread(s): {rate / 1e6:.2f} M "
              f"element-steps/s of the time loop ({steps} steps in {wall:.2f} s)")


if __name__ == "__main__":
    main()
