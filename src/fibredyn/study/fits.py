"""Power laws of a study's metrics against a parameter (issue 17: the density study).

For a numeric parameter whose positive values span a factor of at least
:data:`MIN_SPAN` (e.g. ``network.n_fibres`` from 2 to 16), each metric of
:data:`FIT_METRICS` is fitted as y = a·x^b, separately for each combination of the
other parameters (e.g. each contact mode).

Method: ordinary least squares of ln y = ln a + b·ln x over the individual finished
runs (not over the means; runs with y ≤ 0 or undefined are left out, and their number
is reported); 95 % confidence intervals from Student's t with n − 2 degrees of freedom
and the standard errors of the least-squares coefficients (the interval of a is
exp of that of ln a). At least three runs over at least two distinct values are
needed; otherwise the row is written with NaN and a note.

Derived metrics (from each run's files, see :func:`derived_metrics`):
``initial_stiffness_mN_per_um`` — the slope dF/du of the force against the frame
displacement over the linear start of the curve; ``strength_mN_per_um`` — the
maximum force per cell width (the extent of the cell across the pull direction).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .values import cell_label

__all__ = ["MIN_SPAN", "FIT_METRICS", "FIT_COLUMNS", "power_law", "fit_power_laws",
           "fit_parameters", "fit_columns", "derived_metrics", "initial_stiffness"]

#: smallest ratio max/min of a parameter's values for a power-law fit
MIN_SPAN = 4.0
#: metrics fitted against the parameter
FIT_METRICS = ("initial_stiffness_mN_per_um", "strength_mN_per_um", "strain_at_max_force",
               "total_failure_strain")
#: columns of fits.csv
FIT_COLUMNS = ("parameter", "group", "metric", "n_runs", "n_values", "n_left_out",
               "exponent", "exponent_ci95_low", "exponent_ci95_high", "exponent_stderr",
               "prefactor", "prefactor_ci95_low", "prefactor_ci95_high", "r2", "method",
               "note")
METHOD = "OLS of ln y on ln x over runs; 95 % CI: Student t (n-2) × standard error"


def power_law(x: Sequence[float], y: Sequence[float]) -> dict[str, Any]:
    """Fit y = a·x^b (least squares in log–log; see the module doc). Points with a
    non-positive or non-finite x or y are left out. Returns exponent, its standard
    error and 95 % interval, prefactor a and its interval, r2, n_runs, n_values,
    n_left_out and a note (empty when the fit is defined)."""
    from scipy import stats

    xa = np.asarray(x, dtype=float)
    ya = np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya) & (xa > 0) & (ya > 0)
    lx, ly = np.log(xa[ok]), np.log(ya[ok])
    n = int(ok.sum())
    out: dict[str, Any] = {"n_runs": n, "n_values": int(np.unique(lx).size),
                           "n_left_out": int(ok.size - n), "method": METHOD, "note": ""}
    nan = {k: math.nan for k in ("exponent", "exponent_ci95_low", "exponent_ci95_high",
                                 "exponent_stderr", "prefactor", "prefactor_ci95_low",
                                 "prefactor_ci95_high", "r2")}
    if n < 3 or out["n_values"] < 2:
        out.update(nan, note=f"not fitted: {n} usable run(s) over {out['n_values']} value(s) "
                             "(needs >= 3 runs, >= 2 values)")
        return out
    X = np.column_stack([np.ones(n), lx])
    coef, *_ = np.linalg.lstsq(X, ly, rcond=None)
    resid = ly - X @ coef
    dof = n - 2
    s2 = float(resid @ resid) / dof if dof > 0 else 0.0
    cov = s2 * np.linalg.inv(X.T @ X)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    t = float(stats.t.ppf(0.975, dof)) if dof > 0 else math.inf
    ss_tot = float(((ly - ly.mean()) ** 2).sum())
    out.update(exponent=float(coef[1]), exponent_stderr=float(se[1]),
               exponent_ci95_low=float(coef[1] - t * se[1]),
               exponent_ci95_high=float(coef[1] + t * se[1]),
               prefactor=float(np.exp(coef[0])),
               prefactor_ci95_low=float(np.exp(coef[0] - t * se[0])),
               prefactor_ci95_high=float(np.exp(coef[0] + t * se[0])),
               r2=1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else 1.0)
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) \
        and math.isfinite(float(v))


def fit_parameters(table: Any, params: Sequence[str]) -> list[str]:
    """The parameters of ``params`` that are numeric with positive values spanning a
    factor >= :data:`MIN_SPAN` over the finished runs."""
    fin = table[table["status"] == "finished"] if "status" in table else table
    out = []
    for p in params:
        if p not in fin:
            continue
        vals = [v for v in fin[p].tolist() if v is not None]
        if not vals or not all(_is_number(v) for v in vals):
            continue
        arr = np.asarray(vals, dtype=float)
        if (arr > 0).all() and np.unique(arr).size >= 2 and arr.max() / arr.min() >= MIN_SPAN:
            out.append(p)
    return out


def fit_power_laws(table: Any, params: Sequence[str] | None = None,
                   metrics: Sequence[str] = FIT_METRICS) -> tuple[Any, Any]:
    """(fits, data): one row per (parameter, group of the other parameters, metric)
    with the columns :data:`FIT_COLUMNS`, and the finished runs used (with a
    ``_fit_group`` column naming the group). ``params``: default the study
    parameters (``table.attrs["params"]``) that :func:`fit_parameters` accepts."""
    import pandas as pd

    all_params = list(table.attrs.get("params", []) if params is None else params)
    chosen = fit_parameters(table, all_params)
    fin = table[table["status"] == "finished"].copy() if "status" in table else table.copy()
    rows = []
    data = []
    for p in chosen:
        others = [o for o in table.attrs.get("params", all_params) if o != p and o in fin]
        groups = fin.groupby(others, dropna=False, sort=False) if others else [((), fin)]
        for key, g in groups:
            key = key if isinstance(key, tuple) else (key,)
            name = _group_label(dict(zip(others, key, strict=True)), others)
            g = g.copy()
            g["_fit_group"] = name
            g["_fit_parameter"] = p
            data.append(g)
            for m in metrics:
                y = pd.to_numeric(g[m], errors="coerce") if m in g else pd.Series(dtype=float)
                res = power_law(g[p].astype(float).to_numpy(), y.to_numpy(float)) if len(y) \
                    else power_law([], [])
                rows.append({"parameter": p, "group": name, "metric": m, **res})
    fits = pd.DataFrame(rows, columns=list(FIT_COLUMNS))
    return fits, (pd.concat(data, ignore_index=True) if data else fin.iloc[0:0])


def _group_label(row: Any, others: Sequence[str]) -> str:
    """The ``group`` label of :func:`fit_power_laws` of a row's other parameters."""
    return ", ".join(f"{o}={cell_label(row[o])}" for o in others) or "all runs"


def fit_columns(summary: Any, fits: Any, params: Sequence[str]) -> Any:
    """``summary`` (the per-point table of :func:`~fibredyn.study.aggregate.aggregate`)
    with the power laws of ``fits`` appended: for every fitted parameter p and metric
    m, the columns ``<m>_exponent_vs_<p>``, ``<m>_exponent_vs_<p>_ci95_low`` and
    ``<m>_exponent_vs_<p>_ci95_high``, each row holding the fit of its group (the runs
    sharing its values of the other parameters; NaN where that fit is undefined)."""
    out = summary.copy()
    if fits is None or not len(fits):
        return out
    for p in dict.fromkeys(fits["parameter"]):
        others = [o for o in params if o != p and o in out]
        groups = out.apply(lambda r, others=others: _group_label(r, others), axis=1)
        fp = fits[fits["parameter"] == p]
        for m in dict.fromkeys(fp["metric"]):
            fm = fp[fp["metric"] == m].set_index("group")
            base = f"{m}_exponent_vs_{p}"
            for col, src in ((base, "exponent"), (f"{base}_ci95_low", "exponent_ci95_low"),
                             (f"{base}_ci95_high", "exponent_ci95_high")):
                out[col] = groups.map(fm[src]).astype(float)
    return out


def initial_stiffness(strain: Sequence[float], force: Sequence[float], gauge_length_um: float,
                      yield_strain: float | None = None) -> float | None:
    """dF/du (mN/µm): least-squares slope through the origin of the force against the
    frame displacement u = ε·L over 0 < ε <= ε_lin, ε_lin = half the yield strain
    (0.02 when there is none), at least 3 points; None if there are too few."""
    e = np.asarray(strain, dtype=float)
    f = np.asarray(force, dtype=float)
    lim = 0.5 * yield_strain if yield_strain and yield_strain > 0 else 0.02
    sel = (e > 0) & (e <= lim) & np.isfinite(f)
    if sel.sum() < 3 or not gauge_length_um or gauge_length_um <= 0:
        return None
    u = e[sel] * gauge_length_um
    return float((u @ f[sel]) / (u @ u))


def _cell_width(config: Mapping[str, Any], summary: Mapping[str, Any]) -> float | None:
    """Extent of the cell across the pull direction, µm."""
    cell = (config.get("network") or {}).get("cell") if isinstance(config, Mapping) else None
    if not isinstance(cell, (list, tuple)) or len(cell) != 2:
        return None
    theta = math.radians(float(summary.get("direction_deg") or 0.0))
    t = (-math.sin(theta), math.cos(theta))  # across the pull direction, (x, z)
    proj = [cx * t[0] + cz * t[1] for cx in (0.0, float(cell[0])) for cz in (0.0, float(cell[1]))]
    return max(proj) - min(proj)


def derived_metrics(config: Mapping[str, Any], summary: Mapping[str, Any],
                    curve: Any = None) -> dict[str, float | None]:
    """``strength_mN_per_um`` and ``initial_stiffness_mN_per_um`` of one run from its
    config record (study_run.json ``config``), summary.json and curve (strain,
    force_mN columns; None: no stiffness)."""
    width = _cell_width(config, summary)
    fmax: Any = summary.get("max_force_mN")
    out: dict[str, float | None] = {
        "strength_mN_per_um": float(fmax) / width if width and _is_number(fmax) else None,
        "initial_stiffness_mN_per_um": None}
    length: Any = summary.get("gauge_length_um")
    if curve is not None and _is_number(length) and "strain" in curve and "force_mN" in curve:
        out["initial_stiffness_mN_per_um"] = initial_stiffness(
            curve["strain"], curve["force_mN"], float(length), summary.get("yield_strain"))
    return out
