"""Fixtures shared by several test files, built once per session.

A session fixture is read-only: a test that changes what it gets (a run folder, a
network) works on a copy (``shutil.copytree``, ``copy.deepcopy``). Tests marked
``slow`` (cold compiles, real studies, whole CLI runs with Ctrl-C) run in the second
pytest call of ``.ci/run`` (``python -m pytest -m slow``); the suite's timings are in
docs/performance.md ("Test suite").
"""

from __future__ import annotations

import warnings

import pytest


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """``(CaseResult, run folder)`` of ``run_case(CaseConfig.smoke(), folder)``, run once
    for test_case.py and test_regression.py, on one Numba thread (the fastest for the
    4-fibre model; the bits do not depend on the count, tests/test_threads.py)."""
    import numba

    from fibredyn import case as case_mod
    from fibredyn.config import CaseConfig

    out = tmp_path_factory.mktemp("smoke")
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", case_mod.QuasiStaticWarning)
            res = case_mod.run_case(CaseConfig.smoke(), out)
    finally:
        numba.set_num_threads(old)
    return res, out


@pytest.fixture(scope="session")
def deposited_40um_6fibres():
    """The deposited network of tests/data/deposited_40um_6fibres_seed2.npz:
    ``generate_network(cell=(40, 40), n_fibres=6, element_length=2, seed=2)`` deposited
    with ``DepositionOptions(velocity=10, settle_time=0.3, final_settle_time=1.0)`` (PAN,
    Table 1), stored so that no test redeposits it. Read-only (the procedures copy it)."""
    from pathlib import Path

    from fibredyn.io.network_file import load_network

    return load_network(Path(__file__).parent / "data" / "deposited_40um_6fibres_seed2.npz")
