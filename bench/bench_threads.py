"""Whole time loops on 1 and 2 threads against model size, idle and with a competing
CPU-bound process: where parallel regions pay (issue 15, fibredyn.threads).

Each model is a thin mat of straight 1 µm-element fibres in five crossed layers
(``bench_contact.layered_mat``: every crossing of neighbouring layers is a contact),
PAN, one edge clamped and the opposite edge pulled at 1 m/s, so every step runs the
beam kernel, the contact passes and the neighbour-list checks. For every size the
thread counts (1, 2 and the automatic choice) are run alternately, ``--repeats`` times,
``--seconds`` of stepping each; the table gives the median and the range of
element-steps/s (medians: on a shared machine the best of a few runs is a lucky
moment). ``--load`` adds one ``python3 -c "while True: pass"`` process for a
second table.

Run: ``python bench/bench_threads.py [--sizes 250 1000 4000 16000] [--repeats 3]
[--seconds 2] [--load both|none|one]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_contact import layered_mat  # noqa: E402

from fibredyn import BeamContact, CentralDifference, NodalMotion, Simulation  # noqa: E402
from fibredyn import threads as fthreads  # noqa: E402
from fibredyn.materials import pan_table1  # noqa: E402


def make_sim(n_elements: int) -> Simulation:
    m = layered_mat(n_elements, material=pan_table1())
    x = m.x0[:, 0]
    lo, hi = float(x.min()), float(x.max())
    left = np.nonzero(x < lo + 1.0)[0]
    right = np.nonzero(x > hi - 1.0)[0]
    cons = [NodalMotion(left, "all", name="left"),
            NodalMotion(right, "x", velocity=1.0, name="pull"),
            NodalMotion(right, (1, 2, 3, 4, 5), name="guide")]
    return Simulation(m, CentralDifference(), contact=[BeamContact()], constraints=cons,
                      failure=False, history_every=100)


def rate(sim: Simulation, threads: int | None, seconds: float) -> float:
    """Element-steps/s of ``sim.run`` for about ``seconds`` (steps in blocks of 20)."""
    E = sim.model.n_elements
    n = 0
    t0 = time.perf_counter()
    while True:
        sim.run(n_steps=20, threads=threads)
        n += 20
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n * E / dt


def table(sizes, repeats: int, seconds: float) -> list[dict]:
    rows = []
    for E in sizes:
        sim = make_sim(E)
        sim.run(n_steps=20, threads=1)  # start and warm
        sim.run(n_steps=20, threads=2)
        res: dict = {"auto": [], 1: [], 2: []}
        auto_n = []
        for _ in range(repeats):
            for th in (1, 2, "auto"):
                r = rate(sim, None if th == "auto" else int(th), seconds)
                res[th].append(r)
                if th == "auto":
                    auto_n.append(sim.timings["threads"])
        best = max(float(np.median(v)) for v in res.values())
        row = {"elements": sim.model.n_elements, "contacts": sim.contact[0].n_active,
               "auto_threads": sorted(set(auto_n))}
        for k, v in res.items():
            row[k] = (float(np.median(v)), min(v), max(v))
        row["auto/best"] = float(np.median(res["auto"])) / best
        rows.append(row)
        print(_fmt(row), flush=True)
    return rows


def _fmt(r: dict) -> str:
    def f(k):
        med, lo, hi = r[k]
        return f"{med / 1e6:.2f} ({lo / 1e6:.2f}–{hi / 1e6:.2f})"
    return (f"| {r['elements']} | {r['contacts']} | {f(1)} | {f(2)} | {f('auto')} "
            f"{r['auto_threads']} | {r['auto/best']:.2f} |")


HEADER = ("| elements | contacts | 1 thread: M el-steps/s median (range) | 2 threads | "
          "automatic [threads chosen] | automatic / best median |\n|---:|---:|---|---|---|---:|")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 1000, 4000, 16000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--load", choices=("both", "none", "one"), default="both")
    a = ap.parse_args(argv)
    if fthreads.max_threads() < 2:
        sys.exit("needs 2 Numba threads (NUMBA_NUM_THREADS >= 2)")
    print(f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC | {platform.platform()} | "
          f"{os.cpu_count()} CPUs | numba {numba.__version__}, layer "
          f"{numba.config.THREADING_LAYER}, OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')} | "
          f"load average {os.getloadavg()[0]:.1f}")
    for load in (("none", "one") if a.load == "both" else (a.load,)):
        hog = None
        if load == "one":
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            time.sleep(0.2)
        fthreads.busy_cores(max_age_s=0)  # a new reading, not one from before the change
        try:
            print(f"\ncompeting CPU-bound processes: {0 if hog is None else 1} "
                  f"(load average at start {os.getloadavg()[0]:.1f})")
            print(HEADER)
            table(a.sizes, a.repeats, a.seconds)
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
    print(f"\nload average at end {os.getloadavg()[0]:.1f}; threading layer used: "
          f"{numba.threading_layer()}")


if __name__ == "__main__":
    main()
