"""Calibration and solver agree end to end (issue 8): a single-fibre simulation with the
fitted material reproduces the input curve within 2 % on stress up to failure."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.fit import fit_bilinear, fit_piecewise, synthetic_curve
from fibredyn.materials import ElastoPlastic, pan_table1
from fibredyn.single_fibre import single_fibre_test


def _compare(mat, strain, stress):
    sim = single_fibre_test(mat)
    e, s = sim["strain"], sim["stress"]
    # at every measured point from the first one up to the failure strain
    sel = (strain > 0.002) & (strain < min(mat.failure_strain, e[-1]) - 1e-3)
    pred = np.interp(strain[sel], e, s)
    return np.max(np.abs(pred - stress[sel]) / stress[sel]), sim["break_strain"]


def test_bilinear_fit_reproduces_table1_curve():
    strain, stress = synthetic_curve(pan_table1(), n=150, noise=0.0, seed=3)
    fit = fit_bilinear(strain, stress)
    err, br = _compare(fit.bilinear, strain, stress)
    assert err < 0.02
    assert br == pytest.approx(0.726, rel=0.01)


def test_piecewise_fit_reproduces_curved_hardening():
    # a saturating hardening law that no bilinear model matches
    truth = ElastoPlastic("curved", 20.0, yield_stress=0.4,
                          hardening_table=[(0.0, 0.4), (0.05, 0.5), (0.15, 0.58), (0.4, 0.63),
                                           (0.8, 0.65)], failure_strain=0.6)
    strain, stress = synthetic_curve(truth, n=200, noise=0.0, seed=0)
    mat = fit_piecewise(strain, stress, n_points=12)
    err, br = _compare(mat, strain, stress)
    assert err < 0.02
    assert br == pytest.approx(0.6, rel=0.02)
