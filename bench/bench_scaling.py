"""How deposition and the tensile test scale with the number of fibres (issue 14).

Two families of mats, each size run in a fresh subprocess (so its peak memory is its
own and a run that is killed by ``--timeout`` leaves the others intact):

* ``cell``   — the paper's 100 µm × 100 µm cell; the density grows with the count.
* ``density``— the default density (10 fibres per 100 µm × 100 µm); the square cell
  grows with the count (side 100·√(N/10) µm), so fibres get longer and the element
  count grows as N^1.5.

For deposition (the paper's sequential procedure, the default) and for the tensile
test through failure separately it records wall time (s), steps, element-steps/s,
contacts after deposition, breaks, and the peak resident memory of the process (MiB);
then fits the log–log slope of wall time against fibre count and against element count.

Run::

    python bench/bench_scaling.py --sizes 10 30 100 --family cell --stages deposit test
    python bench/bench_scaling.py --plot docs/images/scaling.png --json bench/scaling.json

Rows are appended to the JSON file as they finish (an interrupted benchmark keeps
them; a size whose test fails or runs past ``--timeout`` keeps its finished deposition
as a row with ``test_stopped`` saying why); ``--plot`` draws the figure from that file.
Rows record the test's frame speed and strain rate (``test_velocity_m_per_s``,
``test_strain_rate_per_us``); rows without them were made at 0.2 /µs in every cell, the
default before the frame speed became the default (20 m/s in any cell of 100 µm or more).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

#: fibres per 100 µm × 100 µm at the default density (the paper's case 2 cell)
DEFAULT_DENSITY = 10


def cell_side_um(n_fibres: int, family: str) -> float:
    """Side of the square cell, µm, of a mat of ``n_fibres`` in a family."""
    if family == "cell":
        return 100.0
    return 100.0 * math.sqrt(n_fibres / DEFAULT_DENSITY)


class _Budget(Exception):
    """The deposition ran past ``--deposit-budget``."""


def _commit() -> str | None:
    """The repository's HEAD commit (short), ``+`` if the tree has changes; None outside git."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+" if dirty else "")


def run_one(n_fibres: int, family: str, stages: list[str], seed: int, threads: int | None,
            max_strain: float | None, sets: dict | None = None,
            deposit_budget: float | None = None, emit=None) -> dict:
    """Generate, deposit and (optionally) test one mat in this process; one result row.
    With ``deposit_budget`` (s) a deposition still going after that long is stopped
    and the row is partial: the fibres deposited, and the forecast of the time left
    (``procedures.forecast``) at that point. ``emit(row)`` is called with the
    deposition's row before the test starts (the parent keeps it if the test fails or
    runs past ``--timeout``: a finished deposition is not lost)."""
    import resource

    import numba

    from fibredyn.config import CaseConfig, apply_overrides

    if threads:
        numba.set_num_threads(threads)
    side = cell_side_um(n_fibres, family)
    over = {"network.n_fibres": n_fibres, "network.seed": seed,
            "network.cell": [side, side]}
    if max_strain is not None:
        over["test.max_strain"] = max_strain
    over.update(sets or {})
    cfg = apply_overrides(CaseConfig.paper_case(2), over)
    row: dict = {"family": family, "n_fibres": n_fibres, "cell_um": side, "seed": seed,
                 "threads": numba.get_num_threads(),
                 "friction_moments": cfg.contact.friction_moments, "commit": _commit()}
    if sets:
        row["set"] = dict(sets)
    t = time.perf_counter()
    net = cfg.generate_network()
    row["generate_s"] = time.perf_counter() - t
    row["n_elements"] = int(net.n_points - net.n_fibres)
    from fibredyn.procedures.deposit import deposit
    from fibredyn.procedures.forecast import Forecast

    t = time.perf_counter()
    fc = Forecast(net.n_fibres)
    seen = {"done": 0, "t": t, "stages": 0, "steps": 0, "contacts": 0}

    def on_stage(rec: dict) -> None:
        now = time.perf_counter()
        seen["done"] += len(rec["fibres"])
        fc.add(seen["done"], rec.get("node_steps", 0), now - seen["t"])
        seen.update(t=now, stages=seen["stages"] + 1, steps=rec["steps"],
                    contacts=rec["contacts"])
        if deposit_budget is not None and now - t > deposit_budget \
                and seen["done"] < net.n_fibres:
            raise _Budget

    try:
        dep = deposit(net, cfg.to_materials(), cfg.to_deposition_options(),
                      on_stage=on_stage)
    except _Budget:
        row.update(partial=True, deposit_s=time.perf_counter() - t,
                   fibres_deposited=seen["done"], deposit_stages=seen["stages"],
                   deposit_steps=seen["steps"], contacts=seen["contacts"],
                   n_nodes=int(net.n_points), forecast_left_s=fc.seconds_left(),
                   forecast_q=fc.exponent(),
                   deposit_peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        return row
    row["deposit_s"] = time.perf_counter() - t
    row["deposit_steps"] = int(dep.n_steps)
    row["deposit_sim_us"] = float(dep.sim_time)
    row["contacts"] = int(dep.n_contacts)
    act = [st["active_nodes"] for st in dep.stages if "active_nodes" in st]
    if act:  # the active set: mean integrated nodes per stage (the last one is all)
        row["deposit_stages"] = len(dep.stages)
        row["deposit_mean_active_nodes"] = float(sum(act) / len(act))
    row["n_nodes"] = int(net.n_points)
    if dep.trace:  # where the deposition's time goes (issue 14 item 1)
        tr = dep.trace
        steps = [t["steps_fall"] + t["steps_settle"] for t in tr]
        row["trace"] = {
            "mean_fall_steps": sum(t["steps_fall"] for t in tr) / len(tr),
            "mean_settle_steps": sum(t["steps_settle"] for t in tr) / len(tr),
            "stages_settle_capped": sum(t["settle_capped"] for t in tr),
            "mean_sub_nodes": sum(t["node_steps"] for t in tr) / max(sum(steps), 1),
            "mean_active_nodes": sum(t["act_node_steps"] for t in tr) / max(sum(steps), 1),
            "max_sub_nodes": max(t["max_sub_nodes"] for t in tr),
            "mean_awake_after": sum(t["awake_nodes"] for t in tr) / len(tr),
            "builds": sum(t["builds"] for t in tr),
            "wakes": sum(t["wakes"] for t in tr),
            "ms_per_step_early": 1e3 * sum(t["wall_s"] for t in tr[:len(tr) // 2])
            / max(sum(steps[:len(tr) // 2]), 1),
            "ms_per_step_late": 1e3 * sum(t["wall_s"] for t in tr[len(tr) // 2:-1])
            / max(sum(steps[len(tr) // 2:-1]), 1),
            "last_stage_s": tr[-1]["stage_wall_s"], "last_stage_steps": steps[-1],
            "fifths": _fifths(tr[:-1], dep.stages[:-1],
                              _touched(dep.stages, dep.contact_pairs))}
    row["deposit_peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if "test" in stages:
        from fibredyn.procedures.tensile import tensile_test

        if emit is not None:  # the deposition's row, kept if the test fails or times out
            emit({**row, "test_stopped": "did not finish"})
        t = time.perf_counter()
        res = tensile_test(dep.network, cfg.to_materials(), cfg.to_tensile_options())
        row["test_s"] = time.perf_counter() - t
        row["test_velocity_m_per_s"] = float(res.summary["velocity_m_per_s"])
        row["test_strain_rate_per_us"] = float(res.summary["strain_rate_per_us"])
        row["test_steps"] = int(res.summary.get("n_steps", 0))
        row["breaks"] = len(res.breaks)
        row["max_force_mN"] = float(res.summary.get("max_force_mN", float("nan")))
        row["test_peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def _touched(stages: list[dict], pairs: np.ndarray) -> dict[int, int]:
    """For every deposited fibre, how many of the fibres deposited before it it touches
    in the final mat (``pairs``: the deposition's (P, 2) contacting fibre pairs; the
    order: the stages'). What a falling fibre must at least interact with."""
    rank = {f: k for k, st in enumerate(stages) for f in st["fibres"]}
    out = {f: 0 for f in rank}
    for a, b in np.asarray(pairs, dtype=np.int64).reshape(-1, 2).tolist():
        if a in rank and b in rank and rank[a] != rank[b]:
            out[a if rank[a] > rank[b] else b] += 1
    return out


def _fifths(tr: list[dict], stages: list[dict] | None = None,
            touched: dict[int, int] | None = None) -> list[dict]:
    """How a stage's cost grows with the mat: per fifth of the stages (the last one, which
    settles the whole network, left out) the mean fall and settle steps, the mean
    sub-model nodes per step (integrated and held collar), the integrated nodes per
    step, the window of the falling fibre(s) at the start of a stage (nodes), builds and
    wakes per stage, the wall time per stage (s) and, with ``stages`` and ``touched``
    (:func:`_touched`), the earlier fibres a fibre of that fifth touches."""
    out = []
    n = len(tr)
    for k in range(5):
        part = tr[k * n // 5:(k + 1) * n // 5]
        if not part:
            continue
        steps = sum(t["steps_fall"] + t["steps_settle"] for t in part)
        row = {
            "stages": len(part),
            "fall_steps": sum(t["steps_fall"] for t in part) / len(part),
            "settle_steps": sum(t["steps_settle"] for t in part) / len(part),
            "sub_nodes": sum(t["node_steps"] for t in part) / max(steps, 1),
            "active_nodes": sum(t["act_node_steps"] for t in part) / max(steps, 1),
            "window_nodes": sum(t["near_in"] for t in part) / len(part),
            "builds": sum(t["builds"] for t in part) / len(part),
            "wakes": sum(t["wakes"] for t in part) / len(part),
            "stage_s": sum(t["stage_wall_s"] for t in part) / len(part)}
        if stages is not None and touched is not None:
            fib = [f for st in stages[k * n // 5:(k + 1) * n // 5] for f in st["fibres"]]
            row["touched_fibres"] = sum(touched[f] for f in fib) / max(len(fib), 1)
        out.append(row)
    return out


def _frame(row: dict) -> str:
    """How the row's test was driven: its frame speed (m/s) and strain rate (/µs); rows
    made before these were recorded ran at 0.2 /µs in every cell (unless ``set``)."""
    if "test_velocity_m_per_s" in row:
        return (f"{row['test_velocity_m_per_s']:.0f} m/s, "
                f"{row['test_strain_rate_per_us']:.3g} /µs")
    if "test_s" not in row:
        return "—"
    sets = row.get("set", {})
    if isinstance(sets.get("test.velocity"), int | float):
        v = float(sets["test.velocity"])
        return f"{v:.0f} m/s, {v / row['cell_um']:.3g} /µs"
    rate = sets.get("test.strain_rate", 0.2)
    return f"{rate * row['cell_um']:.0f} m/s, {rate:g} /µs"


#: the curve label of rows made at today's default test speed (TestConfig.frame_speed)
DEFAULT_DRIVE = "min(20 m/s, 0.2 /µs × L)"


def _drives(row: dict) -> set[str]:
    """The default test-speed rule the row was made under: ``DEFAULT_DRIVE`` (rows that
    record their speed, made since the default is the frame at 20 m/s, or 0.2 /µs in a
    cell under 100 µm) or "0.2 /µs" (the default of every row made before). In the 100 µm
    cell the two are the same test, but a curve keeps to the rows of one rule, so that
    it is not a mix of runs made at different times and loads."""
    if "test_s" not in row or row.get("set"):
        return set()
    if "test_velocity_m_per_s" in row:
        return {DEFAULT_DRIVE}
    return {"0.2 /µs"}


def _series(rows: list[dict], fam: str, stage: str, drive: str | None) -> list[dict]:
    """The rows of one curve (one per size, the latest): a family's deposition, or its
    tests that satisfy ``drive`` (:func:`_drives`)."""
    by_n: dict[int, dict] = {}
    for r in rows:
        if r["family"] == fam and f"{stage}_s" in r and not r.get("set") \
                and not r.get("partial") and (drive is None or drive in _drives(r)):
            by_n[r["n_fibres"]] = r
    return [by_n[n] for n in sorted(by_n)]


def _slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope of log y against log x."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    den = sum((a - mx) ** 2 for a in lx)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly, strict=True)) / den if den else math.nan


def _rate(row: dict, stage: str) -> float:
    """Element-steps per second of a stage (M)."""
    s = row.get(f"{stage}_s")
    n = row.get(f"{stage}_steps")
    return row["n_elements"] * n / s / 1e6 if s and n else math.nan


def table(rows: list[dict]) -> str:
    """Markdown table of the rows, the fitted slopes per family and stage, and how the
    deposition's stages grow (the ``fifths`` of the trace)."""
    out = ["| family | fibres | elements | cell µm | deposit s | steps | sub-model nodes "
           "per step | M el-steps/s | contacts | test frame | test s | steps | M el-steps/s | "
           "breaks | peak MiB | load |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---|"]
    partial = [r for r in rows if r.get("partial")]
    rows = [r for r in rows if not r.get("partial")]
    stopped: list[str] = []
    for r in rows:
        peak = max(r.get("deposit_peak_mib", 0.0), r.get("test_peak_mib", 0.0))
        test = (f"{r['test_s']:.1f} | {r['test_steps']} | {_rate(r, 'test'):.2f} | {r['breaks']}"
                if "test_s" in r else "— | — | — | —")
        if r.get("test_stopped"):
            stopped.append(f"- {r['family']}, {r['n_fibres']} fibres: the test did not "
                           f"finish ({r['test_stopped']})")
        fam = r["family"] + "".join(f", {k}={v}" for k, v in r.get("set", {}).items())
        sub = r.get("trace", {}).get("mean_sub_nodes")
        load = "–".join(f"{r[k]:.1f}" for k in ("load_start", "load_average")
                        if r.get(k) is not None)
        out.append(f"| {fam} | {r['n_fibres']} | {r['n_elements']} | {r['cell_um']:.0f} | "
                   f"{r['deposit_s']:.1f} | {r['deposit_steps']} | "
                   f"{'—' if sub is None else f'{sub:.0f}'} | {_rate(r, 'deposit'):.2f} | "
                   f"{r['contacts']} | {_frame(r)} | {test} | {peak:.0f} | {load} |")
    out.append("")
    out += stopped
    for r in partial:
        left = r.get("forecast_left_s")
        out.append(f"- {r['family']}, {r['n_fibres']} fibres ({r['n_elements']} elements): "
                   f"stopped by the budget after {r['deposit_s']:.0f} s at fibre "
                   f"{r['fibres_deposited']} ({r['deposit_stages']} stages, "
                   f"{r['deposit_steps']} steps, {r['contacts']} contacts, peak "
                   f"{r['deposit_peak_mib']:.0f} MiB, load {r.get('load_start') or 0:.1f}–"
                   f"{r.get('load_average') or 0:.1f}); forecast time left "
                   + ("—" if left is None else
                      f"{left:.0f} s (cumulative cost ∝ n^{r['forecast_q']:.2f})"))
    drives = sorted(set().union(*(_drives(r) for r in rows)))
    for fam in sorted({r["family"] for r in rows}):
        for stage, drive in [("deposit", None)] + [("test", d) for d in drives]:
            rs = _series(rows, fam, stage, drive)
            if len(rs) >= 2:
                out.append(f"- {fam}, {stage}{'' if drive is None else f' ({drive})'}: "
                           "log–log slope of wall time against fibres "
                           f"{_slope([r['n_fibres'] for r in rs], [r[f'{stage}_s'] for r in rs]):.2f}, "
                           f"against elements "
                           f"{_slope([r['n_elements'] for r in rs], [r[f'{stage}_s'] for r in rs]):.2f}")
    for r in rows:
        fifths = r.get("trace", {}).get("fifths")
        if not fifths:
            continue
        out += ["", f"{r['family']}, {r['n_fibres']} fibres, per fifth of the stages: "
                "fall / settle steps per stage, sub-model nodes per step, builds / wakes "
                "per stage, s per stage", ""]
        out += [f"- {k + 1}: {f['fall_steps']:.0f} / {f['settle_steps']:.0f}, "
                f"{f['sub_nodes']:.0f}, {f['builds']:.1f} / {f['wakes']:.1f}, "
                f"{f['stage_s']:.2f}" for k, f in enumerate(fifths)]
    return "\n".join(out)


def plot(rows: list[dict], path: str) -> None:
    """Log–log wall time against fibre count (left) and element count (right), per
    family and stage, with a line of linear cost; the rows' dates in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6))
    colour = {"cell": "C0", "density": "C1"}
    label = {"cell": "100 µm cell", "density": "default density"}
    drives = sorted(set().union(*(_drives(r) for r in rows)))
    curves = [(fam, "deposit", None, "o-") for fam in colour] + \
        [(fam, "test", d, ("s--", "^-.", "v:")[i % 3]) for fam in colour
         for i, d in enumerate(drives)]
    for ax, xkey, xname in ((axes[0], "n_fibres", "fibres"), (axes[1], "n_elements", "elements")):
        for fam, stage, drive, ls in curves:
            rs = _series(rows, fam, stage, drive)
            if not rs:
                continue
            x = [r[xkey] for r in rs]
            t = [r[f"{stage}_s"] for r in rs]
            sl = f", slope {_slope(x, t):.2f}" if len(rs) >= 2 else ""
            what = stage if drive is None else f"test at {drive}"
            ax.loglog(x, t, ls, color=colour[fam], label=f"{what}, {label[fam]}{sl}")
        dep = [r for r in rows if "deposit_s" in r and not r.get("set")
               and not r.get("partial")]
        if dep:
            r0 = min(dep, key=lambda r: r[xkey])
            x1 = max(r[xkey] for r in dep)
            ax.loglog([r0[xkey], x1], [r0["deposit_s"], r0["deposit_s"] * x1 / r0[xkey]], ":",
                      color="grey", label="linear cost")
        ax.set_xlabel(xname)
        ax.set_ylabel("wall time, s")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    dates = sorted({r.get("date", "?") for r in rows})
    threads = sorted({str(r.get("threads", "?")) for r in rows})
    fig.suptitle("Sequential deposition and tensile test through failure, wall time "
                 f"(one process per size, {'/'.join(threads)} thread(s), "
                 f"{', '.join(dates)}; bench/bench_scaling.py)", fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 30, 100, 300, 1000])
    ap.add_argument("--family", nargs="+", default=["cell", "density"],
                    choices=["cell", "density"])
    ap.add_argument("--stages", nargs="+", default=["deposit", "test"],
                    choices=["deposit", "test"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None, help="Numba threads (default: automatic)")
    ap.add_argument("--max-strain", type=float, default=None, help="end of the test (default: case's)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per size, s")
    ap.add_argument("--json", default="bench/scaling.json", help="rows are appended here")
    ap.add_argument("--plot", default=None, help="draw the figure from --json and stop")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case override for every size, as fibredyn run --set (a "
                         "TOML value or none), e.g. deposition.sleep_speed=0.5; recorded "
                         "in the row")
    ap.add_argument("--deposit-budget", type=float, default=None, metavar="S",
                    help="stop a deposition still going after S s: a partial row with "
                         "the fibres deposited and the forecast time left (no test)")
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    from fibredyn.config import ConfigError, parse_override

    try:
        sets = dict(parse_override(kv) for kv in a.set)
    except ConfigError as e:
        raise SystemExit(f"--set: {e}") from None
    if a.one:  # child process: one size; its rows as JSON lines on stdout, last = final
        fam, n = a.one.split(":")

        def emit(row: dict) -> None:
            print(json.dumps(row), flush=True)
        emit(run_one(int(n), fam, a.stages, a.seed, a.threads, a.max_strain, sets,
                     a.deposit_budget, emit))
        return
    path = Path(a.json)
    if a.plot:
        rows = [json.loads(s) for s in path.read_text().splitlines() if s.strip()]
        plot(rows, a.plot)
        print(table(rows))
        return
    head = (f"# scaling — {datetime.datetime.now().isoformat(timespec='seconds')} — "
            f"{platform.platform()}, {os.cpu_count()} CPUs"
            + (f", load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""))
    print(head, flush=True)
    rows = []
    for fam in a.family:
        for n in a.sizes:
            cmd = [sys.executable, __file__, "--one", f"{fam}:{n}", "--seed", str(a.seed),
                   "--stages", *a.stages]
            if a.threads:
                cmd += ["--threads", str(a.threads)]
            if a.max_strain is not None:
                cmd += ["--max-strain", str(a.max_strain)]
            for kv in a.set:
                cmd += ["--set", kv]
            if a.deposit_budget is not None:
                cmd += ["--deposit-budget", str(a.deposit_budget)]
            load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
            stop = None
            try:
                p = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
                out, err = p.stdout, p.stderr
                if p.returncode != 0:
                    stop = (err.strip().splitlines() or ["(no message)"])[-1]
                    print(f"{fam} {n}: failed\n{err[-2000:]}")
            except subprocess.TimeoutExpired as exc:
                out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else exc.stdout or ""
                stop = f"over --timeout {a.timeout:.0f} s"
                print(f"{fam} {n}: over {a.timeout:.0f} s, stopped (larger sizes skipped)")
            lines = [s for s in (out or "").strip().splitlines() if s.startswith("{")]
            if stop is not None and not lines:
                break
            row = json.loads(lines[-1])
            if stop is not None:  # the deposition finished, the test did not
                row["test_stopped"] = stop[:500]
            row["date"] = datetime.date.today().isoformat()
            row["load_start"] = load0  # load average before and after the row
            row["load_average"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
            rows.append(row)
            with path.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
            if stop is not None:
                break
    print(table(rows))


if __name__ == "__main__":
    main()
