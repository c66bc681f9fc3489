"""Regression: the smoke case reproduces its stored result (curve and metrics).

The reference (tests/data/regression_smoke.json) was produced by this code; a change of
the physics or of a default shows up here. Tolerances allow for floating-point
differences between machines (the run is deterministic on one machine)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

REF = json.loads((Path(__file__).parent / "data" / "regression_smoke.json").read_text())


@pytest.fixture(scope="module")
def smoke(smoke_run):
    """run_case(CaseConfig.smoke()), run once per session (tests/conftest.py)."""
    return smoke_run[0]


def test_metrics_match_reference(smoke):
    s = smoke.summary
    for k in ("max_force_mN", "strain_at_max_force", "absorbed_energy_nJ"):
        assert s[k] == pytest.approx(REF[k], rel=0.02), k
    for k in ("n_fibres", "n_breaks", "n_contacts"):
        assert s[k] == REF[k], k


def test_curve_matches_reference(smoke):
    c = smoke.curve
    e = np.asarray(REF["curve_strain"])
    f = np.asarray(REF["curve_force_mN"])
    got = np.interp(e, c["strain"], c["force_mN"])
    # up to the first break (after it, fragments make the curve chaotic)
    first = smoke.breaks["strain"].min() if len(smoke.breaks) else np.inf
    sel = e < 0.95 * first
    assert sel.sum() >= 3
    np.testing.assert_allclose(got[sel], f[sel], rtol=0.02, atol=1e-3 * f.max())
