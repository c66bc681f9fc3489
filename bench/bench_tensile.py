"""Where the time of the paper's tensile test goes (issue 3): contact against beam forces.

Generates and deposits a case network (the paper's case 2 by default, or a denser one),
then runs the tensile test with :meth:`BeamContact.compute` and
:meth:`BeamForces.compute` timed inside the time loop, every neighbour-list update
included. Prints both totals, their ratio and the list's full rebuilds and partial
updates, with the machine and date.

Run: ``python bench/bench_tensile.py [--fibres 10] [--mode sequential] [--repeats 1]``
(``--fibres 100 --mode simultaneous``: a 4717-element network, about 3 minutes).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numba

from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.contact.beam_contact import BeamContact
from fibredyn.elements.beam import BeamForces
from fibredyn.procedures.deposit import deposit
from fibredyn.procedures.tensile import tensile_test


class _Timed:
    """Adds the wall time of ``cls.compute`` to ``self.total`` while installed."""

    def __init__(self, cls) -> None:
        self.cls = cls
        self.total = 0.0
        self._orig = cls.compute

    def __enter__(self) -> _Timed:
        orig = self._orig

        def compute(obj, *args):
            t0 = time.perf_counter()
            out = orig(obj, *args)
            self.total += time.perf_counter() - t0
            return out

        self.cls.compute = compute
        return self

    def __exit__(self, *exc) -> None:
        self.cls.compute = self._orig


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fibres", type=int, default=10)
    ap.add_argument("--mode", default="sequential", choices=["sequential", "simultaneous"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="tensile tests on the network")
    a = ap.parse_args(argv)
    cfg = apply_overrides(CaseConfig.paper_case(2), {
        "network.n_fibres": a.fibres, "network.seed": a.seed, "deposition.mode": a.mode})
    net = cfg.generate_network()
    t0 = time.perf_counter()
    dep = deposit(net, cfg.to_materials(), cfg.to_deposition_options())
    t_dep = time.perf_counter() - t0
    print(f"## fibredyn tensile-test split — {datetime.datetime.now().isoformat(timespec='seconds')}")
    print()
    print(f"{platform.platform()} | os.cpu_count() = {os.cpu_count()} | Numba threads "
          f"{numba.get_num_threads()} | numba {numba.__version__}"
          + (f" | load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""))
    print()
    print(f"{a.fibres} fibres ({a.mode} deposition, {t_dep:.1f} s), "
          f"{dep.network.n_points - a.fibres} elements")
    print()
    print("| run | steps | breaks | test wall s | contact s | beam forces s | contact / beam "
          "| list: full rebuilds + partial updates |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    for k in range(a.repeats):
        with _Timed(BeamContact) as tc, _Timed(BeamForces) as tb:
            t0 = time.perf_counter()
            res = tensile_test(dep.network, cfg.to_materials(), cfg.to_tensile_options())
            wall = time.perf_counter() - t0
        s = res.summary
        print(f"| {k + 1} | {s['n_steps']} | {len(res.breaks)} | {wall:.2f} | {tc.total:.2f} "
              f"| {tb.total:.2f} | {tc.total / tb.total:.2f} | "
              f"{s.get('contact_list_builds')} + {s.get('contact_list_partial_updates')} |")


if __name__ == "__main__":
    main()
