"""Compare the points of a quasi-static study with its slowest, unscaled point.

Run: ``python bench/quasistatic_compare.py STUDY_DIR [--metrics ...]`` on the output of
``fibredyn sweep examples/quasistatic_study.toml``. The reference of each seed is the
run with the smallest ``test.strain_rate`` and no mass scaling (with ``--ratio k``: the
unscaled run of the seed at 1/k of the run's rate, the issue's "4× slower" with k = 4);
every other run of the same seed is compared with it: relative change of each metric (target < 2 %), plus the
run's added-mass fraction and peak kinetic/internal energy ratio from summary.json.
With ``--metrics ... strain_at_95pct_max_force`` also the strain where the force first
reaches 95 % of its maximum (from curve.csv): where a dense mat's plateau begins.
Prints a Markdown table and the worst change per point.

``--run STUDY_TOML`` first runs the study into STUDY_DIR itself, faster than
``fibredyn sweep`` when its points vary only ``test.*`` keys: each seed's network is
generated and deposited once and every point's tensile test runs on it (the same
networks and tests as the sweep's runs, whose depositions repeat per point; each
seed's deposited network is kept as ``deposited_seed<N>.npz`` and read by a rerun). Each run
folder gets ``summary.json`` (plus ``wall_s``) and ``study_run.json`` as the sweep's, and
``curve.csv`` (the force–strain curve's columns: strain, force_mN, ...). ``--seeds 0 1``
runs only those seeds, ``--rates 0.1`` only those points (several processes can share
the folder, each with its own runs).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

METRICS = ("max_force_mN", "strain_at_max_force", "total_failure_strain")


def _load(study: Path) -> list[dict]:
    rows = []
    for rd in sorted((study / "runs").iterdir()):
        s, r = rd / "summary.json", rd / "study_run.json"
        if not (s.is_file() and r.is_file()):
            continue
        run = json.loads(r.read_text())
        summ = json.loads(s.read_text())
        if (rd / "curve.csv").is_file():
            summ[PLATEAU] = _plateau_strain(rd / "curve.csv")
        rows.append({"id": rd.name, "params": run.get("params", {}),
                     "seed": run.get("seed", run.get("params", {}).get("network.seed")),
                     "summary": summ})
    return rows


#: an extra metric, from curve.csv: the first strain at which the force reaches 95 % of
#: its maximum — where a dense mat's force plateau begins; the strain at the maximum
#: itself can jump along a flat plateau
PLATEAU = "strain_at_95pct_max_force"


def _plateau_strain(csv: Path) -> float:
    """First strain of ``csv`` (columns strain, force_mN) with the force ≥ 0.95 × max."""
    import numpy as np
    import pandas as pd

    c = pd.read_csv(csv)
    f = c["force_mN"].to_numpy()
    if f.size == 0:
        return math.nan
    return float(c["strain"].to_numpy()[int(np.argmax(f >= 0.95 * f.max()))])


def run_study(toml: str, out: Path, seeds: list[int] | None = None,
              rates: list[float] | None = None) -> None:
    """Run a study whose points vary only ``test.*`` keys (see the module doc);
    ``seeds``: only these network seeds (several processes can share one STUDY_DIR,
    one seed each)."""
    import time

    import numpy as np
    import pandas as pd

    from fibredyn.io.network_file import load_network, save_network
    from fibredyn.procedures.deposit import deposit
    from fibredyn.procedures.tensile import tensile_test
    from fibredyn.study import load_study

    st = load_study(toml)
    bad = sorted({k for p in st.points for k in p if not k.startswith("test.")})
    if bad:
        raise SystemExit(f"{toml}: --run needs points that vary only test.* keys, not {bad}")
    by_seed: dict[int, list] = {}
    for spec in st.runs():
        rate = spec.params.get("test.strain_rate")
        if (seeds is None or spec.seed in seeds) and (rates is None or rate in rates):
            by_seed.setdefault(spec.seed, []).append(spec)
    for seed, specs in by_seed.items():
        todo = [r for r in specs if not (out / "runs" / r.run_id / "summary.json").is_file()]
        if not todo:
            continue
        cfg0 = todo[0].config
        # the seed's deposited network is kept (a killed study does not deposit again)
        kept = out / f"deposited_seed{seed}.npz"
        if kept.is_file():
            network = load_network(kept)
            print(f"seed {seed}: deposited network read from {kept}", flush=True)
        else:
            t = time.perf_counter()
            network = deposit(cfg0.generate_network(), cfg0.to_materials(),
                              cfg0.to_deposition_options()).network
            out.mkdir(parents=True, exist_ok=True)
            save_network(kept, network)
            print(f"seed {seed}: deposited in {time.perf_counter() - t:.1f} s", flush=True)
        for r in todo:
            t = time.perf_counter()
            res = tensile_test(network, r.config.to_materials(),
                               r.config.to_tensile_options())
            rd = out / "runs" / r.run_id
            rd.mkdir(parents=True, exist_ok=True)
            summ = {**res.summary, "wall_s": time.perf_counter() - t}
            # the curve too (strain, force_mN, ...): where two maxima lie; summary.json
            # last, as it marks the run finished
            pd.DataFrame({k: np.asarray(v) for k, v in res.curve.items()
                          if np.ndim(v) == 1}).to_csv(rd / "curve.csv", index=False)
            (rd / "study_run.json").write_text(json.dumps(
                {"params": r.params, "seed": seed}, default=float, indent=1))
            (rd / "summary.json").write_text(json.dumps(summ, default=float, indent=1))
            print(f"{r.run_id} {r.params}: {summ['wall_s']:.1f} s, {summ.get('n_steps')} steps",
                  flush=True)


def _key(params: dict) -> tuple:
    return tuple(sorted((k, v) for k, v in params.items() if k != "network.seed"))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study")
    ap.add_argument("--metrics", nargs="+", default=list(METRICS))
    ap.add_argument("--run", metavar="STUDY_TOML", default=None,
                    help="run the study into STUDY first (points may vary only test.*)")
    ap.add_argument("--ratio", type=float, default=None,
                    help="compare each run with the unscaled run of its seed at 1/RATIO of "
                         "its rate (default: with the seed's slowest unscaled run)")
    ap.add_argument("--seeds", type=int, nargs="+", default=None,
                    help="with --run: only these network seeds")
    ap.add_argument("--rates", type=float, nargs="+", default=None,
                    help="with --run: only the points of these test.strain_rate values")
    a = ap.parse_args(argv)
    if a.run:
        run_study(a.run, Path(a.study), a.seeds, a.rates)
    rows = _load(Path(a.study))
    if not rows:
        raise SystemExit(f"{a.study}: no finished runs")

    def rate(r: dict) -> float:
        """The run's strain rate, 1/µs, as the run recorded it (summary.json's
        ``strain_rate_per_us``; older runs: their ``test.strain_rate`` point, else the
        default of their time, 0.1)."""
        s = r["summary"]
        if "strain_rate_per_us" in s:
            return float(s["strain_rate_per_us"])
        if s.get("velocity_m_per_s") and s.get("gauge_length_um"):
            return float(s["velocity_m_per_s"]) / float(s["gauge_length_um"])
        return float(r["params"].get("test.strain_rate", 0.1))

    def scaled(r: dict) -> bool:
        return r["params"].get("test.target_dt") not in (None, "none")

    refs: dict = {}
    for r in rows:
        if scaled(r):
            continue
        if r["seed"] not in refs or rate(r) < rate(refs[r["seed"]]):
            refs[r["seed"]] = r
    unscaled = {(r["seed"], rate(r)): r for r in rows if not scaled(r)}

    def reference(r: dict) -> dict | None:
        """The slowest unscaled run of the seed, or (``--ratio k``) the unscaled run of
        the seed at 1/k of the run's rate (None if there is none)."""
        if a.ratio is None:
            return refs.get(r["seed"])
        want = rate(r) / a.ratio
        for (seed, rt), ref in unscaled.items():
            if seed == r["seed"] and math.isclose(rt, want, rel_tol=1e-6):
                return ref
        return None
    print("| point | seed | reference rate /µs | " + " | ".join(f"Δ {m}" for m in a.metrics)
          + " | added mass | max KE/IE | steps | test s |")
    print("|---|---:|---:|" + "---:|" * len(a.metrics) + "---:|---:|---:|---:|")
    worst: dict[tuple, float] = {}
    for r in sorted(rows, key=lambda r: (repr(_key(r["params"])), r["seed"])):
        ref = reference(r)
        if ref is None or ref is r:
            continue
        ch = []
        for m in a.metrics:
            x, y = r["summary"].get(m), ref["summary"].get(m)
            ch.append(math.nan if x is None or y in (None, 0) else (x - y) / abs(y))
        k = _key(r["params"])
        worst[k] = max([worst.get(k, 0.0)] + [abs(c) for c in ch if math.isfinite(c)])
        s = r["summary"]
        am = s.get("added_mass_fraction", s.get("added_mass_ratio", math.nan))
        ke = s.get("max_kinetic_to_internal_energy", math.nan)
        label = ", ".join(f"{k2}={v}" for k2, v in k)
        print(f"| {label} | {r['seed']} | {rate(ref):g} | " + " | ".join(f"{c:+.2%}" for c in ch)
              + f" | {am:.3g} | {ke:.3g} | {s.get('n_steps', '—')} | "
              + (f"{s['wall_s']:.1f} |" if "wall_s" in s else "— |"))
    print()
    for k, w in worst.items():
        print(f"- {', '.join(f'{k2}={v}' for k2, v in k)}: worst change {w:.2%}"
              + (" (within 2 %)" if w < 0.02 else " (beyond 2 %)"))


if __name__ == "__main__":
    main()
