"""How well the deposition bar's time-left forecast reads (procedures/forecast.py).

Deposits one mat with the paper's sequential procedure (one thread), keeps every
stage's fibres, node-steps and wall time, and replays the forecast at 20, 40, 60 and
80 % of the fibres: forecast seconds left against the seconds the rest really took,
and against the plain ETA of a progress bar (fibres left × the mean time per fibre of
the last 10 stages). The per-stage trace is written to ``--json`` so that
``--replay`` can redo the comparison without the deposition.

    python bench/bench_forecast.py --fibres 100 --json /tmp/forecast100.json
    python bench/bench_forecast.py --replay /tmp/forecast100.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import time


def run(n_fibres: int, cell_um: float, seed: int) -> dict:
    import numba

    from fibredyn.config import CaseConfig
    from fibredyn.procedures.deposit import deposit

    numba.set_num_threads(1)
    cfg = CaseConfig.model_validate({"network": {"n_fibres": n_fibres, "seed": seed,
                                                 "cell": [cell_um, cell_um]}})
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    dep = deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options())
    wall = time.perf_counter() - t0
    stages = [{"fibres": int(tr["fibres"]), "node_steps": int(tr["node_steps"]),
               "wall_s": float(tr["stage_wall_s"])} for tr in dep.trace]
    return {"n_fibres": n_fibres, "cell_um": cell_um, "seed": seed, "deposit_s": wall,
            "stages": stages, "date": datetime.date.today().isoformat(),
            "machine": f"{platform.platform()}, {os.cpu_count()} CPUs",
            "load_start": load0, "load_end": os.getloadavg()[0]}


def replay(rec: dict) -> list[dict]:
    from fibredyn.procedures.forecast import Forecast, format_duration

    st = rec["stages"][:-1]          # the last stage is the whole network's final settle
    total = rec["n_fibres"]
    done = [0]
    for s in st:
        done.append(done[-1] + s["fibres"])
    rows = []
    for share in (0.2, 0.4, 0.6, 0.8):
        k = next(i for i in range(1, len(done)) if done[i] >= share * total)
        fc = Forecast(total)
        for i in range(k):
            fc.add(done[i + 1], st[i]["node_steps"], st[i]["wall_s"])
        true_left = sum(s["wall_s"] for s in st[k:])
        last = st[max(0, k - 10):k]
        plain = (total - done[k]) * sum(s["wall_s"] for s in last) / sum(
            s["fibres"] for s in last)
        got = fc.seconds_left()
        rows.append({"fibres_done": done[k], "true_left_s": true_left,
                     "forecast_s": got, "plain_eta_s": plain, "exponent": fc.exponent()})
        print(f"{done[k]:5d} of {total}: left {format_duration(true_left):>10}  "
              f"forecast {format_duration(got or 0):>10} ({(got or 0) / true_left:5.2f}×, "
              f"q = {fc.exponent() or 0:.2f})  plain ETA {format_duration(plain):>10} "
              f"({plain / true_left:5.2f}×)")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fibres", type=int, default=100)
    ap.add_argument("--cell", type=float, default=100.0, help="side of the cell, µm")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write the per-stage trace and the replay here")
    ap.add_argument("--replay", help="replay a trace written by --json")
    a = ap.parse_args()
    if a.replay:
        with open(a.replay, encoding="utf-8") as fh:
            rec = json.load(fh)
    else:
        rec = run(a.fibres, a.cell, a.seed)
        print(f"# {rec['n_fibres']} fibres, {rec['cell_um']:g} µm cell: deposited in "
              f"{rec['deposit_s']:.1f} s, {len(rec['stages'])} stages; {rec['date']}, "
              f"{rec['machine']}, load {rec['load_start']:.2f} → {rec['load_end']:.2f}")
    rec["replay"] = replay(rec)
    if a.json and not a.replay:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(rec, fh, indent=1)


if __name__ == "__main__":
    main()
