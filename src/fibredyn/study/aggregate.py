"""Tables of a study: :func:`collect` (one row per run, rebuilt from the run
folders: results.csv / .parquet), :func:`aggregate` (mean ± std per parameter point,
the paper's Table 2: table.csv), :func:`format_table`, and the curves of a point
(:func:`load_run_curves`, :func:`mean_curve`)."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fibredyn._files import atomic_output, atomic_path, read_json
from fibredyn.errors import ConfigError, FibredynError
from fibredyn.run_folder import RunFolder

from .folder import RUN_SPEC_FILE, RUN_STATUS_FILE, plan_of, run_status
from .values import canon, cell_label, table_value

__all__ = ["TABLE_METRICS", "collect", "aggregate", "format_table", "params_of",
           "load_run_curves", "mean_curve"]

#: Metrics of the mean ± std table (the paper's Table 2 has the first two).
TABLE_METRICS = (
    "max_force_mN",
    "total_failure_strain",
    "strain_at_max_force",
    "yield_strain",
    "n_breaks",
    "absorbed_energy_nJ",
)

_FIXED_COLUMNS = ("run_id", "point", "seed", "status", "error", "wall_s", "warnings")


def _flat_metrics(summary: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in summary.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flat_metrics(v, key + "_"))
        elif v is None or isinstance(v, (bool, int, float, str)):
            out[key] = v
        else:
            out[key] = canon(v)
    return out


def collect(out_dir: str | os.PathLike, write: bool = True) -> Any:
    """One row per run of the study in ``out_dir``, rebuilt from the run folders:
    run_id, point, seed, every study parameter (dotted names), status ("finished",
    "failed", "incomplete", "pending"), error, wall_s (the run's own time), warnings
    (those the run emitted, e.g. not quasi-static), then every summary.json metric
    (nested tables flattened with ``_``).

    With ``write``: ``results.csv`` and, when pyarrow is importable,
    ``results.parquet`` (``df.attrs["parquet"]`` says which)."""
    import pandas as pd

    out = Path(out_dir)
    runs_dir = out / "runs"
    if not runs_dir.is_dir():
        raise FibredynError(f"{out} is not a study output directory (no runs/ folder)")
    plan = plan_of(out)
    if plan and isinstance(plan.get("runs"), list):
        run_ids = [r["run_id"] for r in plan["runs"] if isinstance(r, dict) and "run_id" in r]
    else:
        run_ids = sorted(d.name for d in runs_dir.iterdir() if (d / RUN_SPEC_FILE).is_file())
    params: list[str] = list(plan.get("params", [])) if plan else []
    rows = []
    metric_order: list[str] = []
    for rid in run_ids:
        rd = runs_dir / rid
        spec = read_json(rd / RUN_SPEC_FILE) or {}
        row: dict[str, Any] = {"run_id": rid, "point": spec.get("point_id"),
                               "seed": spec.get("seed")}
        sp = spec.get("params") or {}
        for k in sp:
            if k not in params:
                params.append(k)
        for k in params:
            row[k] = table_value(sp.get(k))
        status, error = run_status(rd)
        st = read_json(rd / RUN_STATUS_FILE) or {}
        row.update(status=status, error=error,
                   wall_s=st.get("wall_s") if status == "finished" else None,
                   warnings="; ".join(st.get("warnings") or []) or None
                   if status == "finished" else None)
        if status == "finished":
            metrics = _flat_metrics(read_json(RunFolder(rd).file("summary")) or {})
            for k in metrics:
                if k not in metric_order:
                    metric_order.append(k)
            row.update({k: v for k, v in metrics.items() if k not in _FIXED_COLUMNS})
            for k, v in _derived(rd, spec, metrics).items():
                if k not in metrics:
                    row[k] = v
                    if k not in metric_order:
                        metric_order.append(k)
        rows.append(row)
    metric_order = [m for m in TABLE_METRICS if m in metric_order] + \
                   [m for m in metric_order if m not in TABLE_METRICS and m not in _FIXED_COLUMNS]
    cols = ["run_id", "point", "seed", *params, "status", "error", "wall_s", "warnings",
            *metric_order]
    df = pd.DataFrame(rows, columns=cols)
    for c in params + metric_order:  # one type per column (Parquet needs it)
        vals = [v for v in df[c] if v is not None and not (isinstance(v, float) and math.isnan(v))]
        if any(isinstance(v, str) for v in vals) and not all(isinstance(v, str) for v in vals):
            df[c] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)
                     for v in df[c]]
    df.attrs["params"] = params
    df.attrs["metrics"] = metric_order
    df.attrs["parquet"] = None
    if write:
        with atomic_output(out / "results.csv", "w") as fh:
            df.to_csv(fh, index=False)
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            df.attrs["parquet"] = "not written: pyarrow is not installed (pip install 'fibredyn[parquet]')"
        else:
            with atomic_path(out / "results.parquet", suffix=".parquet") as tmp:
                df.to_parquet(tmp, index=False)
            df.attrs["parquet"] = str(out / "results.parquet")
    return df


def _derived(run_dir: Path, spec: Mapping[str, Any], summary: Mapping[str, Any]) -> dict:
    """The derived metrics of a finished run (:func:`fibredyn.study.fits.derived_metrics`)."""
    import pandas as pd

    from .fits import derived_metrics

    curve = None
    with contextlib.suppress(OSError, ValueError, KeyError):
        curve = pd.read_csv(RunFolder(run_dir).file("curve"), usecols=["strain", "force_mN"])
    cfg = spec.get("config")
    return derived_metrics(cfg if isinstance(cfg, Mapping) else {}, summary, curve)


def params_of(df: Any) -> list[str]:
    params = df.attrs.get("params") if hasattr(df, "attrs") else None
    if params is None:  # e.g. read back from results.csv: parameters are the dotted names
        params = [c for c in df.columns if "." in str(c)]
    return [p for p in params if p in df.columns]


def aggregate(df: Any, by: Sequence[str] | None = None,
              metrics: Sequence[str] = TABLE_METRICS) -> Any:
    """Mean, standard deviation (ddof = 1) and count of each metric over the finished
    runs of each group (default: each parameter point, i.e. by every parameter; no
    parameters: one row for all runs, the paper's Table 2). Columns: the ``by``
    values, point (ids), n_runs, n_finished, n_failed, then ``<metric>_mean``,
    ``<metric>_std``, ``<metric>_count`` (count: runs where the metric is defined,
    e.g. total_failure_strain is empty for a run that never failed)."""
    import pandas as pd

    by = list(params_of(df) if by is None else by)
    for b in by:
        if b not in df.columns:
            raise ConfigError(f"aggregate: by = {b!r} is not a column "
                              f"(parameters: {', '.join(params_of(df)) or 'none'})")
    groups = df.groupby(by, dropna=False, sort=False) if by else [((), df)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        row: dict[str, Any] = dict(zip(by, key, strict=True))
        pts = [p for p in dict.fromkeys(g["point"]) if p is not None] if "point" in g else []
        row["point"] = ",".join(str(p) for p in pts)
        fin = g[g["status"] == "finished"] if "status" in g else g
        row["n_runs"] = len(g)
        row["n_finished"] = len(fin)
        row["n_failed"] = int((g["status"] == "failed").sum()) if "status" in g else 0
        for m in metrics:
            vals = pd.to_numeric(fin[m], errors="coerce") if m in fin else pd.Series(dtype=float)
            vals = vals.dropna()
            row[f"{m}_mean"] = float(vals.mean()) if len(vals) else math.nan
            row[f"{m}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else math.nan
            row[f"{m}_count"] = int(len(vals))
        rows.append(row)
    out = pd.DataFrame(rows)
    out.attrs["params"] = by
    return out


def format_table(agg: Any, metrics: Sequence[str] = ("max_force_mN", "total_failure_strain",
                                                     "strain_at_max_force", "yield_strain",
                                                     "n_breaks", "absorbed_energy_nJ")) -> str:
    """Text table of an :func:`aggregate` frame, cells ``mean ± std``."""
    by = list(agg.attrs.get("params", [])) if hasattr(agg, "attrs") else []
    heads = ["point", *by, "runs", *metrics]
    lines = []
    for _, r in agg.iterrows():
        cells = [str(r.get("point", "")), *[cell_label(r[b]) for b in by],
                 f"{r['n_finished']}/{r['n_runs']}"]
        for m in metrics:
            mu, sd, n = r.get(f"{m}_mean"), r.get(f"{m}_std"), r.get(f"{m}_count", 0)
            if mu is None or (isinstance(mu, float) and math.isnan(mu)):
                cells.append("–")
            elif sd is None or (isinstance(sd, float) and math.isnan(sd)):
                cells.append(f"{mu:.4g} (n={n})")
            else:
                cells.append(f"{mu:.4g} ± {sd:.2g}" + ("" if n == r["n_finished"] else f" (n={n})"))
        lines.append(cells)
    widths = [max(len(h), *(len(c[i]) for c in lines)) if lines else len(h)
              for i, h in enumerate(heads)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*heads), *(fmt.format(*c) for c in lines)])



def load_run_curves(out: Path, table: Any, point: str) -> list[tuple[Any, bool, str]]:
    """(Curve, failed_totally, run_id) of the finished runs of a point."""
    from fibredyn.experiment import Curve

    res = []
    sub = table[(table["point"] == point) & (table["status"] == "finished")]
    for _, r in sub.iterrows():
        path = RunFolder(out / "runs" / r["run_id"]).file("curve")
        try:
            c = Curve.from_csv(path, name=f"{r['run_id']} (seed {r['seed']})", kind="simulation")
        except FibredynError:
            continue
        tfs = r.get("total_failure_strain")
        failed = tfs is not None and not (isinstance(tfs, float) and math.isnan(tfs))
        res.append((c, failed, r["run_id"]))
    return res


def mean_curve(curves: Sequence[Any], failed: Sequence[bool] | None = None, n: int = 400,
               strain_max: float | None = None) -> dict[str, np.ndarray]:
    """Mean and standard deviation of force–strain curves on a common strain grid.

    A curve contributes where it was computed; beyond its last point it contributes
    a force of 0 if its network failed completely (``failed``), otherwise nothing.
    Returns strain, mean, std (ddof = 1; 0 with one curve) and count."""
    if not curves:
        raise ValueError("mean_curve: no curves")
    failed = [False] * len(curves) if failed is None else list(failed)
    end = max(float(c.strain[-1]) for c in curves) if strain_max is None else float(strain_max)
    grid = np.linspace(0.0, max(end, 1e-12), n)
    ys = np.full((len(curves), n), np.nan)
    for i, c in enumerate(curves):
        s, f = np.asarray(c.strain, float), np.asarray(c.force_mN, float)
        inside = (grid >= s[0]) & (grid <= s[-1])
        ys[i, inside] = np.interp(grid[inside], s, f)
        if failed[i]:
            ys[i, grid > s[-1]] = 0.0
    count = np.sum(np.isfinite(ys), axis=0)
    safe = np.where(np.isfinite(ys), ys, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, safe.sum(axis=0) / np.maximum(count, 1), np.nan)
        dev = np.where(np.isfinite(ys), ys - mean, 0.0)
        std = np.where(count > 1, np.sqrt((dev * dev).sum(axis=0) / np.maximum(count - 1, 1)), 0.0)
    return {"strain": grid, "mean": mean, "std": std, "count": count}
