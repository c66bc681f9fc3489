"""Studies: random realizations and parametric sweeps of one base case.

The seed paper runs five realizations of its case 2 that differ only in the fibre
orientations (Fig. 8, Table 2) and names the parametric studies the model is for
(fibre diameter and properties, density, orientation distribution, contact). A
*study* is a list of case configurations made by overriding one base configuration;
each run is the normal flow of :func:`fibredyn.case.run_case`.

Study file (TOML)
-----------------
::

    [study]
    name = "diameter-vs-contact"
    description = "optional free text"
    base = "case.toml"          # optional: a case file, relative to this file
    realizations = 3            # seeds = base seed + 0, 1, 2 ...
    # seeds = [11, 12, 13]      # ... or explicit seeds (both: same length)
    # experiment = ["measured.csv"]  # optional: measured curves for the report (Fig. 9)

    [study.grid]                # optional: cartesian product, any dotted config field
    "network.diameter" = [0.4, 0.6]
    "contact.mode" = ["frictional", "bonded"]
    "network.orientation" = ["isotropic", {dist = "von_mises", angle_deg = 0, kappa = 2}]

    [[study.points]]            # optional: explicit parameter points
    "network.n_fibres" = 12
    [[study.points]]
    "network.n_fibres" = 24

    [base]                      # optional: case overrides applied to the base
    "test.max_strain" = 1.4     #   (or as tables: [base.test] max_strain = 1.4)

* ``base`` absent: the :class:`~fibredyn.config.CaseConfig` defaults. ``[base]``
  overrides apply on top of the base file (or of the defaults).
* Parameter points: each ``[[study.points]]`` entry combined with each grid
  combination (points × grid; a key may not appear in both). Neither: one point,
  the base itself (realizations only).
* Every point runs with every seed; the seed goes into ``network.seed``
  (:data:`SEED_FIELD`); a point may not set the seed itself.
* Keys may be written quoted (``"network.diameter"``) or as TOML tables/dotted keys
  (``network.diameter = [...]`` in ``[study.grid]``); a table is read as a namespace
  when it names a config section, otherwise it is a value (e.g. an orientation
  distribution ``{dist = "von_mises", ...}``).

Every configuration is resolved and validated by :meth:`Study.runs` before any run
starts; a bad value stops the study with a :class:`~fibredyn.errors.ConfigError`
naming the run and the field.

Output folder
-------------
::

    DIR/study.toml               copy of the study file (when loaded from one)
    DIR/study.json               the plan: parameters, points, seeds, run ids
    DIR/runs/<run_id>/           one run: run_case's files (config.toml, manifest.json,
                                 curve.csv, summary.json, ...), study_run.json (its
                                 spec), study_status.json, error.txt if it failed
    DIR/results.csv|.parquet     one row per run (collect)
    DIR/table.csv                mean ± std per parameter point (aggregate; Table 2)
    DIR/curves_<point>.png       all force–strain curves of a point (Fig. 8)
    DIR/mean_curve_<point>.png   mean curve ± 1 std (and mean_curve_<point>.csv)
    DIR/metric_vs_<param>.png    metrics against each varied parameter (readable axis
                                 names, the paper's values as reference lines)
    DIR/fits.csv, power_laws_<param>.png   power laws y = a·x^b against a parameter that
                                 spans a factor >= 4 (exponents, 95 % intervals)
    DIR/comparison.csv, compare_<point>.png, realization_vs_experiment_<point>.png
                                 with measured curves (Table 2, Fig. 9)

Run ids are ``p<point>_s<seed index>`` (``p003_s002``), stable for a given study
file. Every output is written atomically by the process that computed it, so a
worker that dies loses no finished run, and the tables are always rebuilt from the
run folders. Running the same study into the same folder again resumes it: runs
whose manifest says ``finished`` are skipped; failed and unfinished ones run again.
A folder holding runs of a *different* study (other parameters, seeds or base) is
refused rather than mixed.

Modules
-------
``schema`` (the study file), ``grid`` (:class:`Study`, points × seeds, resolved
configs), ``folder`` (the output folder's layout), ``worker`` (one run in a worker),
``scheduler`` (:func:`run_study`: lock, process pool, Dask), ``aggregate``
(:func:`collect`, :func:`aggregate`), ``fits`` (power laws), ``figures`` and
``report`` (:func:`report`), ``cli`` (``sweep_main``/``report_main``, which run the
``fibredyn sweep``/``report`` commands of :mod:`fibredyn.cli`).

Execution
---------
Locally: a :class:`concurrent.futures.ProcessPoolExecutor` (spawn) on all cores by
default, each worker limited to one Numba thread (``threads_per_worker``) so that
processes × threads does not oversubscribe the machine; ``workers=1`` runs in this
process. On a cluster: ``scheduler="tcp://host:8786"`` or a
``dask.distributed.Client`` — Dask's own scheduler does the placement (the optional
``dask`` extra; the run folder must be on a file system the workers share).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fibredyn._lazy import lazy_exports

#: public name → its module (loaded on first use: a worker that runs cases needs none
#: of the report's plotting)
_EXPORTS = {
    "TABLE_METRICS": ".aggregate", "collect": ".aggregate",
    "format_table": ".aggregate", "mean_curve": ".aggregate", "report_main": ".cli",
    "sweep_main": ".cli", "plot_curves": ".figures", "plot_mean_curve": ".figures",
    "plot_metric_vs_param": ".figures", "FIT_METRICS": ".fits",
    "fit_power_laws": ".fits", "power_law": ".fits", "RunSpec": ".grid", "Study": ".grid",
    "load_study": ".grid", "ReportResult": ".report",
    "StudyResult": ".scheduler", "run_study": ".scheduler", "SEED_FIELD": ".schema",
}


__getattr__ = lazy_exports(__name__, globals(), _EXPORTS)

# two functions share their module's name: bound here, so that importing the submodule
# (which sets the package attribute to the module) cannot shadow them
from .aggregate import aggregate  # noqa: E402
from .report import report  # noqa: E402

if TYPE_CHECKING:
    from .aggregate import TABLE_METRICS, collect, format_table, mean_curve
    from .cli import report_main, sweep_main
    from .figures import plot_curves, plot_mean_curve, plot_metric_vs_param
    from .fits import FIT_METRICS, fit_power_laws, power_law
    from .grid import RunSpec, Study, load_study
    from .report import ReportResult
    from .scheduler import StudyResult, run_study
    from .schema import SEED_FIELD

__all__ = [
    "SEED_FIELD",
    "TABLE_METRICS",
    "FIT_METRICS",
    "RunSpec",
    "Study",
    "StudyResult",
    "ReportResult",
    "load_study",
    "run_study",
    "collect",
    "aggregate",
    "format_table",
    "mean_curve",
    "report",
    "fit_power_laws",
    "power_law",
    "plot_curves",
    "plot_mean_curve",
    "plot_metric_vs_param",
    "sweep_main",
    "report_main",
]
