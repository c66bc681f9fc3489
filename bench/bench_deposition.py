"""Deposition wall time (issue 4): the paper-size network and one ten times denser.

Run: ``python bench/bench_deposition.py [--fibres 10] [--factor 10] [--mode sequential]``.
Prints fibres, elements, steps, simulated time, wall time and contacts, with the machine
and date. The first run of a fresh checkout includes Numba compilation, reported apart.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numba

from fibredyn.materials import pan_table1
from fibredyn.network.generate import generate_network
from fibredyn.procedures.deposit import DepositionOptions, deposit


def one(n_fibres: int, mode: str, seed: int = 0) -> dict:
    net = generate_network(cell=(100.0, 100.0), n_fibres=n_fibres, element_length=2.0, seed=seed)
    t = time.perf_counter()
    res = deposit(net, [pan_table1()], DepositionOptions(mode=mode))
    wall = time.perf_counter() - t
    return {"fibres": n_fibres, "elements": net.n_points - n_fibres, "steps": res.n_steps,
            "sim_us": res.sim_time, "wall_s": wall, "contacts": res.n_contacts,
            "max_pen": res.max_penetration}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fibres", type=int, default=10, help="paper-size network (default 10)")
    ap.add_argument("--factor", type=int, default=10, help="density factor of the dense case")
    ap.add_argument("--mode", default="sequential", choices=["sequential", "simultaneous"])
    args = ap.parse_args()
    print(f"# deposition benchmark — {datetime.date.today()} — {platform.platform()}, "
          f"{os.cpu_count()} CPUs, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads)")
    t = time.perf_counter()
    one(2, args.mode)
    print(f"warm-up (compile or cache load): {time.perf_counter() - t:.1f} s")
    print("| fibres | elements | mode | steps | simulated µs | wall s | contacts | max pen. / (r_i+r_j) |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|")
    for n in (args.fibres, args.fibres * args.factor):
        r = one(n, args.mode)
        print(f"| {r['fibres']} | {r['elements']} | {args.mode} | {r['steps']} | {r['sim_us']:.1f} | "
              f"{r['wall_s']:.1f} | {r['contacts']} | {r['max_pen']:.2f} |")


if __name__ == "__main__":
    main()
