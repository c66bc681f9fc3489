"""A dense mat's deposition against its references (issue 14 item 1 at scale): the
default active set, the full integration and variants, each with the tensile test of
the mat it deposited.

The slow equivalence tests compare the active set with the full integration at 6, 10
and 30 fibres; this runs the comparison where the mat is dense (300 fibres in the
paper's 100 µm cell: hours for the full integration on one core). One run per call,
so that runs can go in parallel processes::

    python bench/bench_deposition_at_scale.py run --fibres 300 --work W --json J
    python bench/bench_deposition_at_scale.py run --fibres 300 --set deposition.active_set=false --work W --json J
    python bench/bench_deposition_at_scale.py run --fibres 300 --set deposition.wake_relative=0.2 --work W --json J
    python bench/bench_deposition_at_scale.py compare --json J --work W

``run`` appends one row to ``J`` (the settings, machine, date, load before and after,
one thread: deposition wall s, steps, contacts, the node heights above the substrate
above the lowest node, which rests on the substrate
(mean, 90 %, largest, µm), per fifth of the stages the integrated and sub-model nodes
per step, the wakes per stage and the earlier fibres a fibre touches; the tensile max
force (mN), strain at max force, total failure strain and breaks) and keeps the
deposited points in ``W``. ``compare`` adds to every row of the same fibre count its
difference from the row without ``--set`` (the default): node distance (mean, 90 %,
largest, in fibre diameters), contact pairs shared, relative change of contacts, mean
height and the tensile results; it rewrites ``J`` and prints a Markdown table.
Units: µm, mN, s.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_scaling import _fifths, _touched  # noqa: E402


def _key(sets: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in sorted(sets.items())) or "default"


def run(n: int, sets: dict, work: Path, out: Path, seed: int) -> dict:
    import numba

    from fibredyn.config import CaseConfig, apply_overrides
    from fibredyn.procedures.deposit import deposit
    from fibredyn.procedures.tensile import tensile_test

    numba.set_num_threads(1)
    cfg = apply_overrides(CaseConfig.paper_case(2),
                          {"network.n_fibres": n, "network.seed": seed, **sets})
    net = cfg.generate_network()
    row: dict = {"fibres": n, "seed": seed, "set": sets, "key": _key(sets),
                 "date": f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
                 "machine": f"{platform.machine()}, {os.cpu_count()} CPUs",
                 "load_before": os.getloadavg()[0]}
    t = time.perf_counter()
    dep = deposit(net, cfg.to_materials(), cfg.to_deposition_options())
    row["deposit_s"] = time.perf_counter() - t
    row.update(deposit_steps=int(dep.n_steps), contacts=int(dep.n_contacts))
    # node heights above the lowest node (which rests on the substrate), µm
    y = dep.network.points[:, 1] - float(dep.network.points[:, 1].min())
    row.update(height_mean_um=float(y.mean()), height_p90_um=float(np.quantile(y, 0.9)),
               height_max_um=float(y.max()))
    if dep.trace:
        row["fifths"] = _fifths(dep.trace[:-1], dep.stages[:-1],
                                _touched(dep.stages, dep.contact_pairs))
    work.mkdir(parents=True, exist_ok=True)
    np.savez(work / f"{n}_{row['key']}.npz", points=dep.network.points,
             pairs=np.asarray(dep.contact_pairs), diameter=float(net.diameter.mean()))
    t = time.perf_counter()
    res = tensile_test(dep.network, cfg.to_materials(), cfg.to_tensile_options())
    s = res.summary
    row.update(test_s=time.perf_counter() - t, max_force_mN=float(s["max_force_mN"]),
               strain_at_max_force=float(s["strain_at_max_force"]),
               total_failure_strain=float(s["total_failure_strain"]), breaks=len(res.breaks),
               load_after=os.getloadavg()[0])
    with out.open("a") as fh:
        fh.write(json.dumps(row) + "\n")
    return row


def compare(out: Path, work: Path) -> None:
    rows = [json.loads(line) for line in out.read_text().splitlines() if line.strip()]
    ref = {r["fibres"]: r for r in rows if r["key"] == "default"}
    print("| fibres | run | deposit s | steps | contacts | mean height µm | integrated nodes, "
          "last fifth | wakes/stage | node distance mean / 90 % / max, D | pairs shared | "
          "max force mN | strain at max | failure strain | breaks | load |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---|")
    for r in rows:
        base = ref.get(r["fibres"])
        if base is not None and r is not base:
            a, b = np.load(work / f"{r['fibres']}_{r['key']}.npz"), \
                np.load(work / f"{r['fibres']}_default.npz")
            d = np.linalg.norm(a["points"] - b["points"], axis=1) / float(b["diameter"])
            pa = {tuple(p) for p in a["pairs"].tolist()}
            pb = {tuple(p) for p in b["pairs"].tolist()}
            r["vs_default"] = {
                "distance_mean_D": float(d.mean()), "distance_p90_D": float(np.quantile(d, .9)),
                "distance_max_D": float(d.max()),
                "pairs_shared": len(pa & pb) / max(len(pa | pb), 1),
                **{k: r[k] / base[k] - 1.0 for k in ("contacts", "height_mean_um",
                                                      "max_force_mN", "strain_at_max_force",
                                                      "total_failure_strain")}}
        v = r.get("vs_default")
        last = r.get("fifths", [{}])[-1]
        dist = (f"{v['distance_mean_D']:.3f} / {v['distance_p90_D']:.2f} / "
                f"{v['distance_max_D']:.2f}" if v else "—")
        shared = f"{100 * v['pairs_shared']:.1f} %" if v else "—"
        nodes = f"{last['active_nodes']:.0f}" if "active_nodes" in last else "all"
        wakes = f"{last['wakes']:.1f}" if "wakes" in last else "—"
        print(f"| {r['fibres']} | {r['key']} | {r['deposit_s']:.0f} | {r['deposit_steps']} | "
              f"{r['contacts']} | {r['height_mean_um']:.3f} | {nodes} | {wakes} | "
              f"{dist} | {shared} | "
              f"{r['max_force_mN']:.3f} | {r['strain_at_max_force']:.4f} | "
              f"{r['total_failure_strain']:.4f} | {r['breaks']} | "
              f"{r['load_before']:.1f}–{r['load_after']:.1f} |")
    out.write_text("".join(json.dumps(r) + "\n" for r in rows))


def main() -> None:
    from fibredyn.config import parse_override

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["run", "compare"])
    ap.add_argument("--fibres", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override (a TOML value), as fibredyn run --set")
    ap.add_argument("--work", default="deposition-at-scale", help="deposited points (.npz)")
    ap.add_argument("--json", default=str(Path(__file__).with_name("deposition_at_scale.json")))
    a = ap.parse_args()
    work, out = Path(a.work), Path(a.json)
    if a.what == "compare":
        compare(out, work)
        return
    sets = dict(parse_override(s) for s in a.set)
    print(json.dumps(run(a.fibres, sets, work, out, a.seed)))


if __name__ == "__main__":
    main()
