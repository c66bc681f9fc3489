"""Where the time of a step of the paper's tensile test goes: integration and bookkeeping,
beam elements, contact (issue 3; docs/performance.md "In the tensile test itself").

The test steps in compiled blocks (:func:`fibredyn._integrator_kernels.run_steps`:
integration, beam forces, beam–beam contact, energies, guard in one call), so the parts
cannot be timed from Python one call at a time. Instead the test runs once, the
arguments of ``--states`` of its block calls, evenly spread over the run, are copied
(the states of the run: yielded elements, the contact list, broken fibres), and from
each copy the block is timed three ways, each over the same steps (up to the block's
stop for Python, at most the steps its prescribed-value tables hold):

* **full**: the block as the run steps it;
* **no contact**: the beam–beam contact left out (``has_contact`` off);
* **no element work**: also every element inactive (the beam driver only zeroes its
  forces and scatters), leaving the integration, constraints, energies and guard.

Contact = full − no contact, beam elements = no contact − no element work, the rest =
no element work, each summed over the states (best of ``--repeats`` per state) and
divided by the steps replayed; Python between blocks = the test's wall time per step −
full. The states drift apart once a part is left out, so the numbers are a split of
the cost per step, not a simulation. Prints the machine, load and date.

Run: ``python bench/bench_tensile.py [--fibres 10] [--mode sequential]``
(``--fibres 100``: a 4 717-element network, its deposition about a minute).
"""

from __future__ import annotations

import argparse
import copy
import datetime
import inspect
import os
import platform
import time

import numba
import numpy as np

import fibredyn.solver as solver
from fibredyn._integrator_kernels import I_NF, I_THREADS, run_steps
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.procedures.deposit import deposit
from fibredyn.procedures.tensile import tensile_test

_NAMES = list(inspect.signature(run_steps.py_func).parameters)
_IX = {n: i for i, n in enumerate(_NAMES)}


def run_capturing(net, cfg, at: list[int]) -> tuple[object, list[list]]:
    """The tensile test with the block arguments copied at the calls ``at``."""
    seen = [0]
    saved: list[list] = []

    def blocks(*args):
        seen[0] += 1
        if seen[0] in at:
            saved.append(copy.deepcopy(list(args)))
        return run_steps(*args)

    solver.run_steps = blocks
    try:
        res = tensile_test(net, cfg.to_materials(), cfg.to_tensile_options())
    finally:
        solver.run_steps = run_steps
    return res, saved


def block_us(args: list, steps: int | None, *, contact: bool, elements: bool,
             repeats: int) -> tuple[int, float]:
    """(steps, best wall µs) of the blocks from a copy of ``args``: ``steps`` None runs
    until the block stops for Python (a stale contact list, a break, an output due,
    at most 500 steps), else exactly that many steps."""
    best = float("inf")
    done = 0
    numba.set_num_threads(int(args[_IX["si"]][I_THREADS]))  # the run's thread count
    for _ in range(repeats):
        b = copy.deepcopy(args)
        b[_IX["history_every"]] = 10 ** 9
        if not contact:
            b[_IX["has_contact"]] = False
        if not elements:
            beam = list(b[_IX["beam"]])
            beam[-1] = np.zeros_like(beam[-1])  # the element kernel's active flags
            b[_IX["beam"]] = tuple(beam)
        done = 0
        t0 = time.perf_counter()
        cap = int(args[_IX["n_max"]])  # the prescribed-value tables hold this many rows
        if steps is None:
            b[_IX["n_max"]] = cap
            done, _how = run_steps(*b)
        else:
            while done < steps:
                b[_IX["n_max"]] = min(steps - done, cap)
                k, _how = run_steps(*b)
                done += k
                b[_IX["si"]][I_NF] = 0  # a new failure: Python's turn in a run
        best = min(best, (time.perf_counter() - t0) * 1e6)
    return done, best


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fibres", type=int, default=10)
    ap.add_argument("--mode", default="sequential", choices=["sequential", "simultaneous"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--states", type=int, default=60, help="states copied from the run")
    ap.add_argument("--repeats", type=int, default=3, help="timings per state and part")
    a = ap.parse_args(argv)
    cfg = apply_overrides(CaseConfig.paper_case(2), {
        "network.n_fibres": a.fibres, "network.seed": a.seed, "deposition.mode": a.mode})
    net = cfg.generate_network()
    t0 = time.perf_counter()
    dep = deposit(net, cfg.to_materials(), cfg.to_deposition_options())
    t_dep = time.perf_counter() - t0
    seen = [0]

    def count(*args):
        seen[0] += 1
        return run_steps(*args)

    solver.run_steps = count
    t0 = time.perf_counter()
    try:
        res = tensile_test(dep.network, cfg.to_materials(), cfg.to_tensile_options())
    finally:
        solver.run_steps = run_steps
    wall = time.perf_counter() - t0
    s = res.summary
    n_calls = seen[0]
    every = max(1, n_calls // a.states)
    _, states = run_capturing(dep.network, cfg, list(range(every, n_calls, every)))
    print(f"## fibredyn tensile-test split — "
          f"{datetime.datetime.now().isoformat(timespec='seconds')}")
    print()
    print(f"{platform.platform()} | os.cpu_count() = {os.cpu_count()} | Numba threads "
          f"{numba.get_num_threads()} | numba {numba.__version__}"
          + (f" | load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""))
    print()
    print(f"{a.fibres} fibres ({a.mode} deposition, {t_dep:.1f} s), "
          f"{dep.network.n_points - a.fibres} elements; test {wall:.2f} s, "
          f"{s['n_steps']} steps, {len(res.breaks)} breaks, {n_calls} block calls, list "
          f"{s.get('contact_list_builds')} full rebuilds + "
          f"{s.get('contact_list_partial_updates')} partial updates "
          f"({wall / s['n_steps'] * 1e6:.0f} µs per step, Python between blocks included)")
    print()
    tot = {"full": 0.0, "no contact": 0.0, "no element work": 0.0}
    n_steps = 0
    for st in states:
        n, t_full = block_us(st, None, contact=True, elements=True, repeats=a.repeats)
        if n == 0:
            continue
        n_steps += n
        tot["full"] += t_full
        tot["no contact"] += block_us(st, n, contact=False, elements=True,
                                      repeats=a.repeats)[1]
        tot["no element work"] += block_us(st, n, contact=False, elements=False,
                                           repeats=a.repeats)[1]
    us = {k: v / n_steps for k, v in tot.items()}
    step_wall = wall / s["n_steps"] * 1e6
    threads = sorted({int(st[_IX["si"]][I_THREADS]) for st in states})
    print(f"{len(states)} states of the run, {n_steps} steps replayed (each state up to "
          f"its block's stop for Python) on the run's {threads} thread(s), best of "
          f"{a.repeats}")
    print()
    print("| part | µs per step | share of the test's step |")
    print("|---|---:|---:|")
    rows = [("beam–beam contact (compiled)", us["full"] - us["no contact"]),
            ("beam elements", us["no contact"] - us["no element work"]),
            ("integration, constraints, energies, guard", us["no element work"]),
            ("Python between blocks (list updates, breaks, history, outputs)",
             step_wall - us["full"]),
            ("the test's step (wall / steps)", step_wall)]
    for name, val in rows:
        print(f"| {name} | {val:.1f} | {val / step_wall:.0%} |")

if __name__ == "__main__":
    main()
