"""Calibration of the fibre material from a single-fibre tensile curve.

The curve is nominal (engineering) stress vs engineering strain, which are directly
the solver's measures (see :mod:`fibredyn.materials`); nothing is converted.

Curve rules (checked by :func:`read_curve` and by every fitting function)
------------------------------------------------------------------------
* at least 5 points, all finite, strain >= 0 and stress >= 0 (no toe/offset correction
  is made: correct a load-cell offset before fitting);
* strain strictly increasing from each row to the next (so no unloading branch: no
  point may come after the maximum strain, and no repeated strain);
* the curve may end with **one failure drop**: the first step where the stress falls by
  more than half the maximum stress, ``σ[j−1] − σ[j] > ½·max σ``. Points ``j, j+1, ...``
  are post-failure and are excluded from fitting; each of them must stay below
  ``½·max σ`` (otherwise the stress "recovers" and the curve is rejected). The failure
  strain is the last strain before the drop, ``ε_f = ε[j−1]``; without a drop it is the
  last strain of the curve. At least 5 points must precede the drop.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares, lsq_linear

from fibredyn.materials import ElastoPlastic, true_stress_strain
from fibredyn.units import stress_factor

MIN_POINTS = 5
#: a failure drop is a step down of more than this fraction of the maximum stress
DROP_FRACTION = 0.5
#: R² a through-origin line must reach on the initial span used for E
R2_LINEAR = 0.999
#: fallback for E when no span reaches R2_LINEAR: points below this fraction of max stress
LINEAR_STRESS_FRACTION = 0.4


class CurveError(ValueError):
    """A tensile curve that cannot be read or fitted; the message names the problem."""


# ============================================================================ reading
_STRAIN_UNITS = {
    None: 1.0,
    "": 1.0,
    "-": 1.0,
    "1": 1.0,
    "mm/mm": 1.0,
    "m/m": 1.0,
    "%": 0.01,
    "pct": 0.01,
    "percent": 0.01,
}
_FORCE_UNITS = {"mn": 1.0, "n": 1.0e3, "un": 1.0e-3, "nn": 1.0e-6}
_LENGTH_UNITS = {None: 1.0, "um": 1.0, "nm": 1.0e-3, "mm": 1.0e3}
#: the columns read_curve uses (any other column is ignored)
_CURVE_NAMES = ("strain", "elongation", "stress", "force")
#: ``name [UNIT]``, ``name (UNIT)``, ``name_UNIT`` (a unit without ``_``) or ``name``
_HEADER = re.compile(r"\s*([A-Za-z]+)\s*(?:\[([^\]]*)\]|\(([^)]*)\)|_([^_\s]*))?\s*")


def _split_header(h: str) -> tuple[str, str | None]:
    """``'stress [MPa]'`` / ``'stress (MPa)'`` / ``'stress_MPa'`` / ``'stress'`` -> (name, unit).

    Only :data:`_CURVE_NAMES` are split off a unit; any other header is kept whole
    (lower case, no unit), so ``strain_energy_nJ`` or ``true_strain`` is not a second
    ``strain`` column."""
    m = _HEADER.fullmatch(h)
    if not m or m.group(1).lower() not in _CURVE_NAMES:
        return h.strip().lower(), None
    unit = next((g for g in m.groups()[1:] if g is not None), None)
    if unit is not None:
        unit = unit.strip().replace("µ", "u").replace("μ", "u").lower()
    return m.group(1).lower(), unit


def _run_curve_message(path: Path, names: list[str]) -> str | None:
    """The error for a network run's ``curve.csv`` (``fibredyn run``'s force–strain
    curve: strain, force_mN, breaks, energies ...), or None for another file."""
    if not any(n == "breaks" or n.endswith("_nj") for n in names):
        return None  # (no need to import the run folder's module)
    from fibredyn.run_folder import CURVE_COLUMNS

    run_only = [c for c in CURVE_COLUMNS[2:] if c.lower() in names]
    if len(run_only) < 2:
        return None
    return (f"curve file {str(path)!r} is a network run's curve.csv (columns strain, "
            f"force_mN, {', '.join(run_only[:3])}, ...: the force on the whole network); "
            "fit-material needs a single-fibre tensile curve: strain (or elongation, µm, "
            "with --gauge-length in µm) and stress with its unit, e.g. 'stress [MPa]', or "
            "force, e.g. force_mN, with --diameter (the fibre diameter in µm)")


def _factor(table: dict, unit: str | None, column: str, allowed: str) -> float:
    if unit not in table:
        raise CurveError(f"column {column!r}: unit {unit!r} is not known; allowed: {allowed}")
    return table[unit]


def read_curve(
    path: str | Path,
    stress_unit: str | None = None,
    diameter: float | None = None,
    gauge_length: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Read a tensile curve from a CSV file with a header row.

    Columns (case-insensitive; unit as ``name_UNIT``, ``name [UNIT]`` or ``name (UNIT)``;
    other columns are ignored; ``#`` lines and blank lines skipped; ``,``/``;``/tab):

    * strain: ``strain`` (dimensionless; ``%`` accepted) **or** ``elongation`` (µm by
      default; nm, mm accepted) with ``gauge_length`` (µm);
    * stress: ``stress`` (GPa, MPa, kPa, Pa: from the header, else ``stress_unit``)
      **or** ``force`` (unit required: mN, N, uN, nN) with ``diameter`` (µm).

    Column names are matched whole: ``strain_energy_nJ`` is not a ``strain`` column.
    A network run's ``curve.csv`` (``fibredyn run``: strain, force_mN, breaks,
    energies, ...) is refused with a message saying what is needed: it is the force on
    the whole network, not a single fibre's.

    Returns ``(strain (N,), stress (N,) GPa)`` as read (post-failure points kept; see
    the module docstring for the rules, checked here). Raises :class:`CurveError`.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise CurveError(f"cannot read curve file {str(p)!r}: {exc.strerror}") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise CurveError(f"curve file {str(p)!r} is empty")
    delim = max([",", ";", "\t"], key=lines[0].count)
    rows = list(csv.reader(lines, delimiter=delim))
    run_msg = _run_curve_message(p, [h.strip().lower() for h in rows[0]])
    if run_msg is not None:
        raise CurveError(run_msg)
    header = [_split_header(h) for h in rows[0]]
    cols: dict[str, tuple[int, str | None]] = {}
    for i, (name, unit) in enumerate(header):
        if name in cols and name in _CURVE_NAMES:
            j = cols[name][0]
            raise CurveError(f"curve file {str(p)!r}: columns {rows[0][j].strip()!r} and "
                             f"{rows[0][i].strip()!r} are both a {name!r} column; keep one")
        cols.setdefault(name, (i, unit))

    def column(name: str) -> np.ndarray:
        i, _ = cols[name]
        out = np.empty(len(rows) - 1)
        for r, row in enumerate(rows[1:]):
            line = r + 2
            if i >= len(row):
                raise CurveError(
                    f"curve file {str(p)!r}, data line {line}: column {name!r} is missing"
                )
            try:
                out[r] = float(row[i])
            except ValueError:
                raise CurveError(
                    f"curve file {str(p)!r}, data line {line}: {name} = {row[i]!r} is not a number"
                ) from None
        return out

    found = [h for h in cols]
    if "strain" in cols:
        strain = column("strain") * _factor(
            _STRAIN_UNITS, cols["strain"][1], "strain", "none, -, %"
        )
    elif "elongation" in cols:
        if gauge_length is None or not gauge_length > 0:
            raise CurveError(
                f"--gauge-length (µm, > 0; gauge_length= in Python) is needed to turn column "
                f"'elongation' into strain; got {gauge_length!r}"
            )
        f = _factor(_LENGTH_UNITS, cols["elongation"][1], "elongation", "um (default), nm, mm")
        strain = column("elongation") * f / gauge_length
    else:
        raise CurveError(
            f"curve file {str(p)!r}: no 'strain' or 'elongation' column; found {found}"
        )

    if "stress" in cols:
        unit = cols["stress"][1]
        if (
            unit is not None
            and stress_unit is not None
            and unit.lower() != stress_unit.strip().lower()
        ):
            raise CurveError(
                f"stress unit {unit!r} in the header conflicts with --stress-unit {stress_unit!r} "
                "(stress_unit= in Python); give one of them"
            )
        unit = unit if unit is not None else stress_unit
        if unit is None:
            raise CurveError(
                "column 'stress' has no unit: name it e.g. 'stress_MPa' or 'stress [GPa]', or "
                "give --stress-unit (GPa, MPa, kPa, Pa; stress_unit= in Python)"
            )
        try:
            fs = stress_factor(unit)
        except ValueError:
            raise CurveError(
                f"column 'stress': unit {unit!r} is not known; allowed: GPa, MPa, kPa, Pa"
            ) from None
        stress = column("stress") * fs
    elif "force" in cols:
        unit = cols["force"][1]
        if unit is None:
            raise CurveError("column 'force' has no unit: name it 'force_mN' or 'force [N]'")
        ff = _factor(_FORCE_UNITS, unit, "force", "mN, N, uN, nN")
        if diameter is None or not diameter > 0:
            raise CurveError(
                f"--diameter (fibre diameter, µm, > 0; diameter= in Python) is needed to turn "
                f"column 'force' into stress; got {diameter!r}"
            )
        stress = column("force") * ff / (math.pi * diameter**2 / 4.0)
    else:
        raise CurveError(f"curve file {str(p)!r}: no 'stress' or 'force' column; found {found}")

    check_curve(strain, stress)
    return strain, stress


# ============================================================================ checks
def check_curve(strain: Any, stress: Any) -> tuple[np.ndarray, np.ndarray, int]:
    """Validate a curve (module rules) and locate the failure drop.

    Returns ``(strain, stress, n_pre)``: float64 copies and the number of points before
    the failure drop (``len(strain)`` without a drop). Raises :class:`CurveError`.
    """
    e = np.array(strain, dtype=np.float64).ravel()
    s = np.array(stress, dtype=np.float64).ravel()
    if e.shape != s.shape:
        raise CurveError(f"strain has {e.size} points but stress has {s.size}")
    if e.size < MIN_POINTS:
        raise CurveError(f"curve has {e.size} points; at least {MIN_POINTS} are needed")
    for name, v in (("strain", e), ("stress", s)):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise CurveError(f"{name} at point {bad[0]} is {v[bad[0]]} (NaN/inf not allowed)")
        neg = np.flatnonzero(v < 0.0)
        if neg.size:
            raise CurveError(
                f"{name} at point {neg[0]} is negative ({v[neg[0]]:.6g}); strain and stress must be >= 0 "
                "(remove the offset first)"
            )
    nonincr = np.flatnonzero(np.diff(e) <= 0.0)
    if nonincr.size:
        i = nonincr[0] + 1
        raise CurveError(
            f"strain is not strictly increasing: point {i} has strain {e[i]:.6g} after {e[i - 1]:.6g}; "
            "no unloading or repeated points are allowed (nothing after the maximum strain)"
        )
    smax = float(s.max())
    if smax <= 0.0:
        raise CurveError("stress is zero everywhere")
    drops = np.flatnonzero(s[:-1] - s[1:] > DROP_FRACTION * smax)
    n_pre = e.size
    if drops.size:
        n_pre = int(drops[0]) + 1
        after = s[n_pre:]
        rec = np.flatnonzero(after >= DROP_FRACTION * smax)
        if rec.size:
            i = n_pre + rec[0]
            raise CurveError(
                f"stress recovers to {s[i]:.6g} GPa at strain {e[i]:.6g} after the failure drop at strain "
                f"{e[n_pre - 1]:.6g}; only a single failure drop at the end of the curve is allowed"
            )
    if n_pre < MIN_POINTS:
        raise CurveError(
            f"only {n_pre} points before the failure drop; at least {MIN_POINTS} are needed"
        )
    return e, s, n_pre


# ============================================================================ fitting
@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_bilinear`.

    Attributes
    ----------
    bilinear : ElastoPlastic
        Fitted (E, σ_y, E_t, ε_f) material.
    piecewise : ElastoPlastic or None
        Table-hardening material with the same E and ε_f (None if not requested).
    rms_error, max_error : float, GPa
        RMS and maximum |σ_model − σ_data| of the bilinear model over the pre-failure points.
    rms_relative, max_relative : float
        The same divided by the maximum data stress.
    piecewise_rms_error, piecewise_max_error : float, GPa
        Same for the piecewise model (nan when absent).
    n_points : int
        Pre-failure points used.
    n_elastic : int
        Points (from the start) used for E.
    elastic_r2 : float
        R² of the through-origin line on those points.
    """

    bilinear: ElastoPlastic
    piecewise: ElastoPlastic | None
    rms_error: float
    max_error: float
    rms_relative: float
    max_relative: float
    piecewise_rms_error: float
    piecewise_max_error: float
    n_points: int
    n_elastic: int
    elastic_r2: float

    @property
    def material(self) -> ElastoPlastic:
        """The bilinear material."""
        return self.bilinear

    def to_toml_block(self, which: str = "bilinear") -> str:
        """``[material]`` TOML table for the case config (``which``: bilinear | piecewise)."""
        if which not in ("bilinear", "piecewise"):
            raise ValueError(f"which = {which!r} is not known; allowed: 'bilinear', 'piecewise'")
        mat = self.bilinear if which == "bilinear" else self.piecewise
        if mat is None:
            raise ValueError(
                "no piecewise material in this fit (fit_bilinear(..., piecewise_points=None))"
            )
        return material_toml_block(mat)

    def summary(self) -> str:
        """Human-readable report (includes true stress/strain at yield and failure, for information)."""
        m = self.bilinear
        lines = [
            f"E   = {m.youngs_modulus:.6g} GPa  (from {self.n_elastic} initial points, R² = {self.elastic_r2:.6f})",
            f"σ_y = {m.yield_stress:.6g} GPa, E_t = {m.tangent_modulus:.6g} GPa, ε_f = {m.failure_strain}",
            f"bilinear error: RMS {self.rms_error:.4g} GPa ({100 * self.rms_relative:.3g} %), "
            f"max {self.max_error:.4g} GPa ({100 * self.max_relative:.3g} %)",
        ]
        if self.piecewise is not None:
            lines.append(
                f"piecewise ({len(self.piecewise.hardening_table or ())} points) error: RMS "
                f"{self.piecewise_rms_error:.4g} GPa, max {self.piecewise_max_error:.4g} GPa"
            )
        pts = [m.yield_strain] + ([m.failure_strain] if m.failure_strain is not None else [])
        et, st = true_stress_strain(pts, m.engineering_stress(np.array(pts)))
        lines.append(
            "true (log) strain / true stress, for information: "
            + ", ".join(f"{a:.4g} / {b:.4g} GPa" for a, b in zip(et, st, strict=True))
        )
        return "\n".join(lines)


def material_toml_block(mat: ElastoPlastic) -> str:
    """``[material]`` TOML table of ``mat`` with units in comments."""
    d = mat.to_dict()
    out = ["[material]", f"name = {_toml_str(d['name'])}"]
    comments = {
        "youngs_modulus": "GPa",
        "poisson": "-  (not fitted: assumed)",
        "density": "µg/µm³ (1180 kg/m³ = 1.18e-6; not fitted: assumed)",
        "yield_stress": "GPa, nominal stress at first yield",
        "tangent_modulus": "GPa, post-yield slope of the nominal stress–engineering strain curve",
        "failure_strain": "-, engineering strain at failure",
    }
    for key in ("youngs_modulus", "poisson", "density", "yield_stress", "tangent_modulus"):
        if key in d:
            out.append(f"{key} = {d[key]!r}  # {comments[key]}")
    if "hardening_table" in d:
        out.append(
            "# (equivalent plastic strain -, yield stress GPa); last slope continues beyond the end"
        )
        out.append("hardening_table = [")
        out.extend(f"    [{a!r}, {s!r}]," for a, s in d["hardening_table"])
        out.append("]")
    if "failure_strain" in d:
        out.append(f"failure_strain = {d['failure_strain']!r}  # {comments['failure_strain']}")
    return "\n".join(out) + "\n"


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _elastic_span(e: np.ndarray, s: np.ndarray) -> tuple[float, int, float]:
    """(E, n, R²) of the through-origin fit σ = Eε on the longest initial span with R² > R2_LINEAR.

    Spans are the first n points, n >= 3; R² = 1 − SS_res/SS_tot (SS_tot about the mean).
    Fallback if no span qualifies: points with σ < 40 % of max σ (at least 2 with ε > 0).
    """
    n = np.arange(1, e.size + 1)
    see, ses, sss, ss = np.cumsum(e * e), np.cumsum(e * s), np.cumsum(s * s), np.cumsum(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        ss_res = sss - ses**2 / see
        ss_tot = sss - ss**2 / n
        r2 = 1.0 - ss_res / ss_tot
    ok = np.flatnonzero((n >= 3) & np.isfinite(r2) & (r2 > R2_LINEAR) & (see > 0))
    if ok.size:
        k = int(ok[-1])
        return float(ses[k] / see[k]), k + 1, float(r2[k])
    mask = s < LINEAR_STRESS_FRACTION * s.max()
    m = int(np.argmin(mask)) if not mask.all() else mask.size  # initial run below 40 %
    if np.count_nonzero(e[:m] > 0) < 2:
        raise CurveError(
            "cannot identify an initial linear part (need >= 2 points below 40 % of max stress)"
        )
    E = float(ses[m - 1] / see[m - 1])
    return E, m, float(r2[m - 1])


def _fit_yield(e: np.ndarray, s: np.ndarray, E: float) -> tuple[float, float]:
    """Least-squares (σ_y, E_t) of the continuous bilinear law with E fixed."""
    smax = float(s.max())

    def model(p: np.ndarray) -> np.ndarray:
        sy, et = p
        return np.where(E * e <= sy, E * e, sy + et * (e - sy / E))

    # start: variable projection on a grid of σ_y (E_t solved linearly for each)
    best = (math.inf, 0.5 * smax, 0.0)
    for sy in np.linspace(0.02, 1.0, 99) * smax:
        pl = E * e > sy
        if np.count_nonzero(pl) < 1:
            continue
        x = e[pl] - sy / E
        et = float(np.clip(np.dot(x, s[pl] - sy) / max(np.dot(x, x), 1e-300), 0.0, 0.999 * E))
        r = model(np.array([sy, et])) - s
        sse = float(r @ r)
        if sse < best[0]:
            best = (sse, sy, et)
    p0 = np.array([best[1], best[2]])
    res = least_squares(
        lambda p: model(p) - s,
        p0,
        bounds=([1e-12 * smax, 0.0], [np.inf, 0.999999 * E]),
        x_scale=[smax, max(smax / max(e[-1], 1e-12), 1e-12)],
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
    )
    return float(res.x[0]), float(res.x[1])


def _bilinear_params(e: np.ndarray, s: np.ndarray) -> tuple[float, float, float, int, float]:
    """(E, σ_y, E_t, n_elastic, R²) on pre-failure points.

    E from :func:`_elastic_span`, then (σ_y, E_t) with E fixed; E is then re-estimated,
    using the points the fitted law calls elastic (ε <= σ_y/E; only if they are >= 3 and
    their through-origin R² exceeds R2_LINEAR) and (σ_y, E_t) refitted, until that set
    stops changing (<= 20 passes).
    """
    E, n_el, r2 = _elastic_span(e, s)
    sy, et = _fit_yield(e, s, E)
    for _ in range(20):
        m = int(np.count_nonzero(e <= sy / E))
        if m < 3 or m == n_el or np.count_nonzero(e[:m] > 0) < 2:
            break
        ee, ss = e[:m], s[:m]
        E_new = float(ee @ ss / (ee @ ee))
        sst = float(((ss - ss.mean()) ** 2).sum())
        r2_new = 1.0 - float(((ss - E_new * ee) ** 2).sum()) / sst if sst > 0 else 1.0
        if not r2_new > R2_LINEAR:  # the fitted law's "elastic" set is not linear: keep E
            break
        E, r2, n_el = E_new, r2_new, m
        sy, et = _fit_yield(e, s, E)
    if not et < E:
        raise CurveError(
            "fitted tangent modulus is not below E; the curve has no clear yield point"
        )
    return E, sy, et, n_el, r2


def fit_bilinear(
    strain: Any,
    stress: Any,
    *,
    name: str = "fitted",
    poisson: float = 0.3,
    density: float = 1.18e-6,
    piecewise_points: int | None = 12,
) -> FitResult:
    """Fit a continuous bilinear law (E, σ_y, E_t) and ε_f to a tensile curve.

    Method: (1) E by least squares of a line through the origin on the longest initial
    span whose R² exceeds 0.999 (fallback: the initial points below 40 % of max stress);
    (2) σ_y and E_t by least squares over all pre-failure points with E fixed
    (scipy.optimize.least_squares, continuous bilinear model); (3) E re-estimated from
    the points the fitted law calls elastic and (2) repeated until that set is stable;
    (4) ε_f = last strain before the final failure drop (module rules).

    ``strain`` (N,), ``stress`` (N,) GPa. ν and ρ are not fitted (given). With
    ``piecewise_points`` a :func:`fit_piecewise` material with the same E is attached.
    """
    e_all, s_all, n_pre = check_curve(strain, stress)
    e, s = e_all[:n_pre], s_all[:n_pre]
    E, sy, et, n_el, r2 = _bilinear_params(e, s)
    ef = float(e[-1])
    if not ef > sy / E:
        raise CurveError(
            f"failure strain {ef:.6g} is not beyond the fitted yield strain {sy / E:.6g}"
        )
    mat = ElastoPlastic(
        name=name,
        youngs_modulus=E,
        poisson=poisson,
        density=density,
        yield_stress=sy,
        tangent_modulus=et,
        failure_strain=ef,
    )
    smax = float(s.max())
    r = mat.engineering_stress(e) - s
    pw = None
    pw_rms = pw_max = math.nan
    if piecewise_points is not None:
        pw = _piecewise(
            e,
            s,
            piecewise_points,
            E,
            n_el,
            None,
            name=f"{name} (piecewise)",
            poisson=poisson,
            density=density,
        )
        rp = pw.engineering_stress(e) - s
        pw_rms, pw_max = float(np.sqrt(np.mean(rp**2))), float(np.abs(rp).max())
    rms, mx = float(np.sqrt(np.mean(r**2))), float(np.abs(r).max())
    return FitResult(
        bilinear=mat,
        piecewise=pw,
        rms_error=rms,
        max_error=mx,
        rms_relative=rms / smax,
        max_relative=mx / smax,
        piecewise_rms_error=pw_rms,
        piecewise_max_error=pw_max,
        n_points=int(n_pre),
        n_elastic=int(n_el),
        elastic_r2=float(r2),
    )


def fit_piecewise(
    strain: Any,
    stress: Any,
    n_points: int = 12,
    *,
    youngs_modulus: float | None = None,
    yield_stress: float | None = None,
    name: str = "fitted (piecewise)",
    poisson: float = 0.3,
    density: float = 1.18e-6,
) -> ElastoPlastic:
    """Material with a hardening table taken straight from the data.

    E comes from the bilinear procedure's initial linear span unless given. Plastic
    points are the pre-failure points whose plastic strain ``α = ε − σ/E`` exceeds the
    noise level of the elastic span (3 × its RMS residual / E); α is made monotone along
    the test (running maximum). The table has ``n_points`` knots in α from 0 to α(ε_f),
    placed at equal arc length along the normalised (α, running-max σ) curve (dense where
    the hardening curves, even for linear hardening). Its yield stresses are the
    least-squares piecewise-linear fit of σ(α) with non-negative increments (an isotonic
    fit: nominal softening in the data is flattened); the first value is the initial
    yield σ_y = σ(α=0), fitted unless ``yield_stress`` is given. ``ε_f`` as in
    :func:`fit_bilinear`. Returns an :class:`ElastoPlastic` with ``hardening_table``.
    """
    e_all, s_all, n_pre = check_curve(strain, stress)
    e, s = e_all[:n_pre], s_all[:n_pre]
    if youngs_modulus is None:
        youngs_modulus, _, _, n_el, _ = _bilinear_params(e, s)
    else:
        n_el = max(int(np.count_nonzero(e * youngs_modulus <= s.max() * LINEAR_STRESS_FRACTION)), 1)
    return _piecewise(
        e,
        s,
        n_points,
        float(youngs_modulus),
        n_el,
        yield_stress,
        name=name,
        poisson=poisson,
        density=density,
    )


def _piecewise(
    e: np.ndarray,
    s: np.ndarray,
    n_points: int,
    E: float,
    n_el: int,
    sy: float | None,
    *,
    name: str,
    poisson: float,
    density: float,
) -> ElastoPlastic:
    if int(n_points) < 2:
        raise ValueError(f"n_points = {n_points!r} is invalid; allowed: >= 2")
    rms_el = float(np.sqrt(np.mean((s[:n_el] - E * e[:n_el]) ** 2)))
    alpha_all = np.maximum.accumulate(np.maximum(e - s / E, 0.0))
    pl = alpha_all > 3.0 * rms_el / E + 1e-12 * e[-1]
    if np.count_nonzero(pl) < 2:
        raise CurveError(
            "fewer than 2 points beyond the elastic range: no hardening data to tabulate"
        )
    alpha, sp = alpha_all[pl], s[pl]
    # knots at equal arc length along the normalised (α, running-max σ) curve from α = 0
    smon = np.maximum.accumulate(sp)
    u = np.concatenate([[0.0], alpha]) / alpha[-1]
    v = np.concatenate([[smon[0]], smon])
    v = (v - v[0]) / (v[-1] - v[0]) if v[-1] > v[0] else np.zeros_like(v)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(u), np.diff(v)))])
    keep = np.concatenate([[True], np.diff(arc) > 0])
    knots = np.interp(np.linspace(0.0, arc[-1], int(n_points)), arc[keep], u[keep] * alpha[-1])
    knots[0] = 0.0
    knots = knots[np.concatenate([[True], np.diff(knots) > 1e-9 * alpha[-1]])]
    if knots.size < 2:
        raise CurveError("plastic strain does not grow beyond yield: no hardening data to tabulate")
    K = knots.size
    # hat-function basis B (n, K) on the knots, linear extrapolation past the last knot
    idx = np.clip(np.searchsorted(knots, alpha, side="right") - 1, 0, K - 2)
    t = (alpha - knots[idx]) / (knots[idx + 1] - knots[idx])
    B = np.zeros((alpha.size, K))
    rows = np.arange(alpha.size)
    B[rows, idx] = 1.0 - t
    B[rows, idx + 1] += t
    # σ_k = σ_0 + Σ_{1<=j<=k} d_j with d_j >= 0 (σ_0 >= 0 free, or fixed to yield_stress)
    C = np.tril(np.ones((K, K)))
    if sy is None:
        res = lsq_linear(B @ C, sp, bounds=(0.0, np.inf), tol=1e-12)
        values = C @ res.x
    else:
        res = lsq_linear(B @ C[:, 1:], sp - sy, bounds=(0.0, np.inf), tol=1e-12)
        values = sy + C[:, 1:] @ res.x
    values = np.maximum.accumulate(values)
    if not values[0] > 0.0:
        raise CurveError("fitted initial yield stress is not positive")
    return ElastoPlastic(
        name=name,
        youngs_modulus=E,
        poisson=poisson,
        density=density,
        yield_stress=float(values[0]),
        hardening_table=np.column_stack([knots, values]),
        failure_strain=float(e[-1]),
    )


# ============================================================================ synthetic data, plots
def synthetic_curve(
    material: ElastoPlastic,
    n: int = 200,
    noise: float = 0.0,
    seed: int = 0,
    *,
    max_strain: float | None = None,
    drop: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic tensile curve of ``material`` for tests and examples.

    ``n`` points evenly spaced in strain from 0 to ε_f (or ``max_strain``), nominal
    stress from :meth:`ElastoPlastic.engineering_stress`, plus Gaussian noise of standard
    deviation ``noise × max stress`` (the origin is kept exact; stresses clipped at 0).
    With ``drop`` and a failure strain, one post-failure point (ε_f + ½Δε, 0) is appended.
    Returns ``(strain (n or n+1,), stress GPa)``.
    """
    end = max_strain if max_strain is not None else material.failure_strain
    if end is None:
        raise ValueError("material has no failure_strain: give max_strain")
    e = np.linspace(0.0, float(end), int(n))
    s = np.asarray(material.engineering_stress(e), dtype=np.float64)
    if noise > 0.0:
        rng = np.random.default_rng(seed)
        s = s + noise * float(s.max()) * rng.standard_normal(s.shape)
        s[0] = 0.0
        s = np.maximum(s, 0.0)
    if drop and material.failure_strain is not None and max_strain is None:
        e = np.append(e, e[-1] + 0.5 * (e[1] - e[0]))
        s = np.append(s, 0.0)
    return e, s


def plot_fit(strain: Any, stress: Any, fit: FitResult, path: str | Path) -> Path:
    """PNG of data vs bilinear vs piecewise fit (nominal stress GPa vs engineering strain).

    Uses a bare matplotlib Figure with the Agg canvas (no pyplot state). Returns the path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    e = np.asarray(strain, dtype=np.float64)
    s = np.asarray(stress, dtype=np.float64)
    fig = Figure(figsize=(6.4, 4.4), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(e, s, "o", ms=3, mfc="none", color="0.3", label="data")
    ef = fit.bilinear.failure_strain or float(e.max())
    x = np.linspace(0.0, ef, 400)
    m = fit.bilinear
    ax.plot(
        x,
        m.engineering_stress(x),
        "-",
        color="C0",
        label=f"bilinear: E={m.youngs_modulus:.4g}, σy={m.yield_stress:.4g}, Et={m.tangent_modulus:.4g} GPa",
    )
    if fit.piecewise is not None:
        ax.plot(x, fit.piecewise.engineering_stress(x), "--", color="C1", label="piecewise table")
    ax.axvline(ef, color="C3", lw=0.8, ls=":", label=f"failure strain εf = {ef:.4g}")
    ax.set_xlabel("engineering strain ε [-]")
    ax.set_ylabel("nominal (engineering) stress σ [GPa]")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, format="png")
    return out
