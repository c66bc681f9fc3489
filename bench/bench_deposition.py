"""Sequential deposition wall time (issues 4 and 14): the active set against the full
integration.

Run: ``python bench/bench_deposition.py [--fibres 10 30 100] [--old 10 30] [--seed 0]``.
For every fibre count (100 µm × 100 µm cell, 2 µm elements, the case defaults) prints
elements, steps, simulated time, wall and CPU time (``time.process_time``), wall time
per fibre, the mean number of integrated nodes per stage, sub-model builds, wakes,
contacts, the largest penetration and an md5 of the deposited points (equal results,
equal md5s); ``--old`` also runs the full integration (``active_set = false``) at those
counts and gives the largest node distance between the two (in diameters) and the
share of common contact pairs. Prints the machine, date and load average before and
after each run (the machine may be shared). The first run of a fresh checkout includes
Numba compilation (the warm-up line).
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import platform
import time

import numba
import numpy as np

from fibredyn.config import CaseConfig
from fibredyn.procedures.deposit import deposit


def one(n_fibres: int, active: bool, seed: int = 0) -> dict:
    cfg = CaseConfig.model_validate({"network": {"n_fibres": n_fibres, "seed": seed}})
    net = cfg.generate_network()
    opt = cfg.to_deposition_options().replace(active_set=active)
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    c = time.process_time()
    res = deposit(net, cfg.to_materials(), opt)
    wall = time.perf_counter() - t
    cpu = time.process_time() - c
    st = res.stages
    return {"fibres": n_fibres, "elements": net.n_points - net.n_fibres, "steps": res.n_steps,
            "sim_us": res.sim_time, "wall_s": wall, "cpu_s": cpu, "contacts": res.n_contacts,
            "md5": hashlib.md5(res.network.points.tobytes()).hexdigest()[:8],
            "max_pen": res.max_penetration, "stages": len(st),
            "active": float(np.mean([s.get("active_nodes", net.n_points) for s in st])),
            "builds": sum(s.get("builds", 0) for s in st),
            "wakes": sum(s.get("wakes", 0) for s in st), "load": (load0, os.getloadavg()[0]),
            "res": res, "diameter": float(net.diameter.mean())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fibres", type=int, nargs="+", default=[10, 30, 100])
    ap.add_argument("--old", type=int, nargs="*", default=[10],
                    help="fibre counts at which the full integration runs too")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"# deposition benchmark — {datetime.datetime.now():%Y-%m-%d %H:%M} — "
          f"{platform.platform()}, {os.cpu_count()} CPUs, numba {numba.__version__} "
          f"({numba.config.NUMBA_NUM_THREADS} threads)")
    t = time.perf_counter()
    one(2, True)
    print(f"warm-up (compile or cache load): {time.perf_counter() - t:.1f} s")
    print("| fibres | elements | path | stages | steps | simulated µs | wall s | CPU s | "
          "s/fibre | nodes/stage | builds | wakes | contacts | max pen. | points md5 | "
          "load 1 min (start, end) |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
    for n in args.fibres:
        runs = [("active set", one(n, True, args.seed))]
        if n in args.old:
            runs.append(("full", one(n, False, args.seed)))
        for name, r in runs:
            print(f"| {r['fibres']} | {r['elements']} | {name} | {r['stages']} | {r['steps']} | "
                  f"{r['sim_us']:.1f} | {r['wall_s']:.1f} | {r['cpu_s']:.2f} | "
                  f"{r['wall_s'] / n:.2f} | {r['active']:.0f} | {r['builds']} | {r['wakes']} | "
                  f"{r['contacts']} | {r['max_pen']:.2f} | {r['md5']} | "
                  f"{r['load'][0]:.1f}, {r['load'][1]:.1f} |", flush=True)
        if len(runs) == 2:
            a, b = runs[0][1]["res"], runs[1][1]["res"]
            d = np.linalg.norm(a.network.points - b.network.points, axis=1)
            pa = {tuple(p) for p in np.asarray(a.contact_pairs).tolist()}
            pb = {tuple(p) for p in np.asarray(b.contact_pairs).tolist()}
            print(f"|  |  | difference | largest node distance {d.max() / runs[0][1]['diameter']:.3f} D, "
                  f"mean {d.mean() / runs[0][1]['diameter']:.3f} D; contact pairs shared "
                  f"{len(pa & pb)} of {len(pa | pb)} |", flush=True)


if __name__ == "__main__":
    main()
