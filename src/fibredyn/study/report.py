"""The report of a study: results.csv/.parquet, table.csv (mean ± std per point, the
paper's Table 2, with the power-law exponents and their 95 % intervals), fits.csv
(power laws), and the pictures: Fig. 8 (all realizations
of a point), the mean curve, Fig. 9 (one realization against a measured curve),
metrics against each varied parameter, and the log–log power-law figure."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fibredyn._files import atomic_output, read_json

from .aggregate import aggregate, collect, format_table, load_run_curves, mean_curve
from .fits import fit_columns, fit_power_laws
from .folder import RUN_SPEC_FILE, plan_of
from .values import safe_name

__all__ = ["ReportResult", "report"]


@dataclass
class ReportResult:
    """Tables and files made by :func:`report` (``fits``: the power laws, or None)."""

    out_dir: Path
    table: Any
    summary: Any
    comparison: Any = None
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    fits: Any = None

    def text(self) -> str:
        """The summary (and comparison, and fitted exponents) as printable text."""
        parts = []
        if self.summary is not None and len(self.summary):
            parts.append("mean ± std per parameter point (finished runs):\n"
                         + format_table(self.summary))
        if self.comparison is not None:
            from fibredyn.experiment import format_comparison

            parts.append("comparison with experiment (Table 2 style):\n"
                         + format_comparison(self.comparison))
        if self.fits is not None and len(self.fits):
            lines = [f"  {r['metric']} vs {r['parameter']} ({r['group']}): b = "
                     f"{r['exponent']:.3f} [{r['exponent_ci95_low']:.3f}, "
                     f"{r['exponent_ci95_high']:.3f}], n = {r['n_runs']}"
                     for _, r in self.fits.iterrows() if math.isfinite(r["exponent"])]
            if lines:
                parts.append("power laws y = a·x^b (95 % intervals; fits.csv):\n"
                             + "\n".join(lines))
        parts.extend(self.notes)
        return "\n\n".join(parts)


def _paper_applies(out: Path, table: Any) -> bool:
    """The paper's values apply when every finished run is a tension test with fibre
    failure (its case 2)."""
    fin = table[table["status"] == "finished"]
    if not len(fin):
        return False
    for rid in fin["run_id"]:
        spec = read_json(out / "runs" / rid / RUN_SPEC_FILE) or {}
        test = (spec.get("config") or {}).get("test") or {}
        if test.get("load", "tension") != "tension" or test.get("failure") is not True:
            return False
    return True


def _closest_to_mean(loaded: list[tuple[Any, bool, str]], table: Any) -> Any:
    """The curve of the realization whose max force is closest to the point's mean."""
    forces = {rid: table.loc[table["run_id"] == rid, "max_force_mN"].astype(float).iloc[0]
              for _, _, rid in loaded} if "max_force_mN" in table else {}
    if not forces:
        return loaded[0][0]
    mean = sum(forces.values()) / len(forces)
    best = min(loaded, key=lambda item: abs(forces[item[2]] - mean))
    return best[0]


def report(out_dir: str | os.PathLike, experiment: Any = None) -> ReportResult:
    """Rebuild ``results.csv``/``.parquet``, ``table.csv``, ``fits.csv`` and the plots
    of the study in ``out_dir`` from its finished runs. Measured curves
    (``experiment``: CSV paths or :class:`~fibredyn.experiment.Curve` objects; default
    those named by the study file's ``study.experiment``) add ``comparison.csv``,
    ``compare_<point>.png`` (all realizations) and
    ``realization_vs_experiment_<point>.png`` (Fig. 9: the realization closest to the
    point's mean max force). Used by ``fibredyn report DIR``."""
    # the figures (matplotlib) load only when a report is drawn
    import pandas as pd

    from fibredyn.experiment import (
        compare_plot,
        comparison_table,
        experiment_metrics,
        load_curves,
    )

    from .figures import (  # noqa: PLC0415
        plot_curves,
        plot_mean_curve,
        plot_metric_vs_param,
        plot_power_laws,
        plot_realization_vs_experiment,
    )

    out = Path(out_dir)
    table = collect(out, write=True)
    files = [out / "results.csv"]
    notes: list[str] = []
    if str(table.attrs.get("parquet") or "").startswith("not written"):
        notes.append(f"results.parquet {table.attrs['parquet']}")
    else:
        files.append(out / "results.parquet")
    params = table.attrs["params"]
    summary = aggregate(table)
    with atomic_output(out / "table.csv", "w") as fh:
        summary.to_csv(fh, index=False)
    files.append(out / "table.csv")

    plan = plan_of(out) or {}
    if experiment is None and plan.get("experiment"):
        experiment = list(plan["experiment"])
    exp_curves = load_curves(experiment) if experiment else []
    reference = _paper_applies(out, table)
    # point_id → label as stored in the plan JSON (untyped; a label may be missing)
    labels: dict[Any, Any] = {p.get("point_id"): p.get("label") for p in plan.get("points", [])
                              if isinstance(p, dict)}
    sim_by_point: dict[str, list[Any]] = {}
    for point in dict.fromkeys(table["point"]):
        if point is None:
            continue
        loaded = load_run_curves(out, table, point)
        if not loaded:
            continue
        curves = [c for c, _, _ in loaded]
        sim_by_point[point] = curves
        name = safe_name(point)
        title = f"{plan.get('name', out.name)} {point}: {labels.get(point) or ''}".strip()
        files.append(plot_curves(curves, out / f"curves_{name}.png",
                                 f"{title} — {len(curves)} realizations (Fig. 8)", reference))
        mc = mean_curve(curves, [f for _, f, _ in loaded])
        files.append(plot_mean_curve(mc, out / f"mean_curve_{name}.png", title,
                                     n_curves=len(curves), reference=reference))
        with atomic_output(out / f"mean_curve_{name}.csv", "w") as fh:
            pd.DataFrame({"strain": mc["strain"], "force_mN_mean": mc["mean"],
                          "force_mN_std": mc["std"], "n_curves": mc["count"]}).to_csv(fh, index=False)
        files.append(out / f"mean_curve_{name}.csv")
        if exp_curves:
            files.append(compare_plot(curves, exp_curves, out / f"compare_{name}.png",
                                      title=title))
            one = _closest_to_mean(loaded, table)
            files.append(plot_realization_vs_experiment(
                one, exp_curves, out / f"realization_vs_experiment_{name}.png",
                f"{title} — one realization against the measurement (Fig. 9)"))
    if len(summary) > 1 and summary["n_finished"].sum() > 0:
        for p in params:
            if summary[p].nunique(dropna=False) > 1:
                files.append(plot_metric_vs_param(summary, p, out / f"metric_vs_{safe_name(p)}.png",
                                                  reference=reference))
    if not sim_by_point:
        notes.append("no finished runs yet: no curves plotted")

    fits = None
    if len(table) and (table["status"] == "finished").any():
        fits, data = fit_power_laws(table)
        if len(fits):
            with atomic_output(out / "fits.csv", "w") as fh:
                fits.to_csv(fh, index=False)
            files.append(out / "fits.csv")
            for p in dict.fromkeys(fits["parameter"]):
                files.append(plot_power_laws(fits, data[data["_fit_parameter"] == p], p,
                                             out / f"power_laws_{safe_name(p)}.png"))
    if fits is not None and len(fits):
        # table.csv again, with the exponents and 95 % intervals of the power laws of
        # each point's group (issue 17; fits.csv has the full fits)
        with atomic_output(out / "table.csv", "w") as fh:
            fit_columns(summary, fits, params).to_csv(fh, index=False)

    comparison = None
    if exp_curves:
        exp_m = [experiment_metrics(c.strain, c.force_mN) for c in exp_curves]
        fin = table[table["status"] == "finished"]
        sims = {}
        for point in sim_by_point:
            rows = fin[fin["point"] == point]
            sims[point] = [{"max_force_mN": r.get("max_force_mN"),
                            "total_failure_strain": r.get("total_failure_strain")}
                           for _, r in rows.iterrows()]
        comparison = comparison_table(sims, exp_m, labels=labels)
        with atomic_output(out / "comparison.csv", "w") as fh:
            comparison.to_csv(fh, index=False)
        files.append(out / "comparison.csv")
    return ReportResult(out_dir=out, table=table, summary=summary, comparison=comparison,
                        files=files, notes=notes, fits=fits)
