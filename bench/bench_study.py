"""Benchmark of a study's local parallelism: N workers against 1 on the same study.

The study: ``--runs`` realizations (seeds) of the smoke case (:meth:`CaseConfig.smoke`,
4 fibres in a 40 µm cell, strain 0.25), or with ``--paper`` of the paper's case 2,
without the optional outputs (ParaView, plots, LS-DYNA deck); ``--set key=value``
changes the case (e.g. ``--set network.n_fibres=8``).

Timed, each into a fresh folder, after one untimed warm-up run (it compiles the Numba
kernels into their on-disk cache, so no configuration pays for compilation):

* ``workers=1``: every run in this process, the automatic thread choice
  (:mod:`fibredyn.threads`: one thread below 1 024 elements, so the smoke case runs on
  one thread; a larger ``--set network.n_fibres`` is timed on 1 and 2 threads);
* ``workers=1, 1 thread``: the same limited to one Numba thread (the per-core baseline;
  for the smoke case the same as ``workers=1``);
* ``workers=N``: a spawn process pool, one Numba thread per worker (the default of
  ``fibredyn sweep``); its time includes starting the workers.

It prints the wall times, the speed-ups, whether every configuration gave the same
per-run metrics, and the machine (platform, CPU count, load average) and date.

Usage: ``python bench/bench_study.py [--runs 4] [--workers 2] [--repeat 1] [--paper] [--set key=value ...]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=4, help="realizations in the study (default 4)")
    ap.add_argument("--workers", type=int, default=2, help="pool size to compare (default 2)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="case override on top of the base case (repeatable)")
    ap.add_argument("--paper", action="store_true",
                    help="the paper's case 2 as the base case instead of the smoke case")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time each configuration this many times and keep the best "
                         "(helps on a shared machine)")
    ap.add_argument("--out", default=None, help="keep the study folders here")
    args = ap.parse_args(argv)

    import numba

    from fibredyn import __version__
    from fibredyn.case import run_case
    from fibredyn.config import CaseConfig, apply_overrides, parse_override
    from fibredyn.study import Study, run_study

    over = {"output.vtk_frames": 0, "output.plots": False, "output.lsdyna": False}
    over.update(dict(parse_override(s) for s in args.set))
    base = apply_overrides(CaseConfig.paper_case(2) if args.paper else CaseConfig.smoke(), over)
    study = Study.create("bench", base=base, realizations=args.runs)

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"date      : {datetime.datetime.now().isoformat(timespec='seconds')}")
    print(f"machine   : {platform.platform()}, {platform.processor() or platform.machine()}")
    load = f"{os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else "n/a"
    print(f"cpus      : {os.cpu_count()} (usable {cores}); load average before {load}")
    print(f"software  : fibredyn {__version__}, Python {platform.python_version()}, "
          f"numba {numba.__version__} (default threads {numba.config.NUMBA_NUM_THREADS})")
    print(f"study     : {args.runs} runs of the {'paper case 2' if args.paper else 'smoke case'}"
          + (f" with {', '.join(args.set)}" if args.set else ""))

    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_study_"))
    root.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        run_case(apply_overrides(base, {"network.seed": 10_000}), None)
        print(f"warm-up   : {time.perf_counter() - t0:.1f} s (one run, compiles or loads "
              "the kernels)")

    configs = [("workers=1", dict(workers=1)),
               ("workers=1, 1 thread", dict(workers=1, threads_per_worker=1)),
               (f"workers={args.workers}", dict(workers=args.workers))]
    times: dict[str, float] = {}
    tables = {}
    for name, kw in configs:
        best = None
        for rep in range(max(1, args.repeat)):
            out = root / (name.replace("=", "").replace(", ", "_").replace(" ", "") + f"_{rep}")
            t0 = time.perf_counter()
            res = run_study(study, out, progress=False, make_report=False, **kw)
            wall = time.perf_counter() - t0
            if not res.ok:
                print(f"{name}: {res.n_failed} runs failed: {res.failed}", file=sys.stderr)
                return 1
            if best is None or wall < best[0]:
                best = (wall, res.table)
        times[name], tables[name] = best
        per_run = best[1]["wall_s"].astype(float)
        print(f"{name:<22}: {times[name]:7.2f} s wall  (runs {per_run.mean():.2f} s each on "
              f"average, {per_run.sum():.2f} s in all)")

    cols = ["run_id", "max_force_mN", "strain_at_max_force", "n_breaks", "absorbed_energy_nJ"]
    ref = tables["workers=1"][cols].reset_index(drop=True)
    same = all(ref.equals(t[cols].reset_index(drop=True)) for t in tables.values())
    par = f"workers={args.workers}"
    print(f"speed-up  : {par} vs workers=1: {times['workers=1'] / times[par]:.2f}x; "
          f"vs workers=1, 1 thread: {times['workers=1, 1 thread'] / times[par]:.2f}x "
          f"(ideal {min(args.workers, cores, args.runs)}x)")
    print(f"same per-run metrics in every configuration: {'yes' if same else 'NO'}")
    if hasattr(os, "getloadavg"):
        print(f"load average after: {os.getloadavg()[0]:.2f}")
    if not args.out:
        print(f"(folders in {root})")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
