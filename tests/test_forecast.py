"""The deposition's time-left forecast (procedures/forecast.py)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from fibredyn.procedures.forecast import Forecast, format_duration


def _feed(fc: Forecast, stop: int, q: float, a: float = 1e4, rate: float = 2e-7,
          noise: float = 0.0, seed: int = 0, timed: bool = True) -> float:
    """Stages of one fibre each up to ``stop`` whose cumulative node-steps are
    S(n) = a·n^q, at ``rate`` s per node-step; returns the true time left after
    ``stop``."""
    rng = np.random.default_rng(seed)
    for n in range(1, stop + 1):
        c = a * (n ** q - (n - 1) ** q) * (1.0 + noise * rng.standard_normal())
        fc.add(n, c, rate * c if timed else None)
    return rate * a * (fc.total ** q - stop ** q)


@pytest.mark.parametrize("q", [1.0, 2.0, 3.2])
def test_a_power_law_cost_is_forecast_exactly(q):
    fc = Forecast(1000)
    truth = _feed(fc, 100, q)
    assert fc.exponent() == pytest.approx(q, abs=1e-9)
    assert fc.seconds_left() == pytest.approx(truth, rel=1e-9)


def test_growing_cost_beats_the_plain_eta_and_noise_is_tolerated():
    fc = Forecast(1000)
    truth = _feed(fc, 100, 3.2, noise=0.3, seed=3)
    plain = 900 * sum(fc._w[-10:]) / 10     # fibres left × the recent time per fibre
    got = fc.seconds_left()
    assert got is not None
    assert abs(got / truth - 1.0) < 0.2
    assert plain < 0.05 * truth             # what a plain ETA would have said


def test_no_forecast_before_enough_stages_or_a_timed_one_and_zero_when_done():
    fc = Forecast(20, min_stages=8)
    _feed(fc, 7, 1.0)
    assert fc.seconds_left() is None and fc.describe() is None
    fc = Forecast(20)
    _feed(fc, 10, 1.0, timed=False)         # restored stages only: no rate yet
    assert fc.exponent() == pytest.approx(1.0) and fc.seconds_left() is None
    fc.add(11, 1e4, 2e-3)                   # one stage timed by this process
    assert fc.seconds_left() == pytest.approx(2e-7 * 1e4 * 11 * ((20 / 11) - 1.0))
    fc = Forecast(10)
    _feed(fc, 10, 1.0)
    assert fc.seconds_left() == 0.0


def test_bad_stages_are_ignored_and_the_exponent_is_bounded():
    fc = Forecast(100)
    fc.add(0, 10.0, 1.0)
    fc.add(2, -1.0, 1.0)
    assert fc._n == []
    fc.add(3, 10.0, 1.0)
    fc.add(3, 10.0, 1.0)                    # not after the last: ignored
    assert fc._n == [3]
    fc = Forecast(100)
    for n in range(1, 20):                  # explosive growth: q clipped to 4.5
        fc.add(n, 10.0 ** n, 1e-6 * 10.0 ** n)
    assert fc.exponent() == pytest.approx(4.5)


def test_describe_and_durations():
    fc = Forecast(1000)
    _feed(fc, 100, 2.0)
    text = fc.describe()
    assert text is not None and text.startswith("left ≈ ") and "n^2.0" in text
    assert format_duration(30) == "30 s"
    assert format_duration(600) == "10 min"
    assert format_duration(2 * 3600 + 5 * 60) == "2 h 05 min"
    assert format_duration(3 * 86400 + 4 * 3600) == "3 d 4 h"


def test_the_deposition_bar_shows_the_forecast(monkeypatch):
    """A real deposition with progress on: once fitted, the bar prints "left ≈"."""
    import tqdm.auto

    from fibredyn.config import CaseConfig
    from fibredyn.procedures import forecast as fmod
    from fibredyn.procedures.deposit import deposit

    out = io.StringIO()
    real = tqdm.auto.tqdm
    monkeypatch.setattr(tqdm.auto, "tqdm",
                        lambda *a, **k: real(*a, **(k | {"file": out, "mininterval": 0})))
    monkeypatch.setattr(fmod.Forecast, "__init__",
                        lambda self, total, min_stages=3: _init(self, total, min_stages))
    cfg = CaseConfig.model_validate({"network": {"n_fibres": 6, "seed": 1}})
    deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options(),
            progress=True)
    assert "left ≈" in out.getvalue()


def test_a_resumed_deposition_forecasts_from_its_checkpoint(monkeypatch, tmp_path):
    """The stages restored from a checkpoint give the forecast its shape: after one
    stage of the resumed process (the rate) the bar has a forecast, which the three
    stages of that process alone (min_stages = 4 here) would not give."""
    import tqdm.auto

    from fibredyn.config import CaseConfig
    from fibredyn.procedures import forecast as fmod
    from fibredyn.procedures.deposit import deposit

    monkeypatch.setattr(fmod.Forecast, "__init__",
                        lambda self, total, min_stages=4: _init(self, total, min_stages))
    cfg = CaseConfig.model_validate({"network": {"n_fibres": 8, "seed": 2}})
    net, mats, opt = cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options()
    ck = tmp_path / "deposit.ck"
    seen: list[int] = []

    class Kill(Exception):
        pass

    def stop_after_5(rec):
        seen.append(len(rec["fibres"]))
        if len(seen) == 5:
            raise Kill

    with pytest.raises(Kill):
        deposit(net, mats, opt, checkpoint_path=ck, checkpoint_every_s=0.0,
                on_stage=stop_after_5)
    assert sum(seen) < 8          # stopped with fibres left
    out = io.StringIO()
    real = tqdm.auto.tqdm
    monkeypatch.setattr(tqdm.auto, "tqdm",
                        lambda *a, **k: real(*a, **(k | {"file": out, "mininterval": 0})))
    resumed: list[int] = []
    deposit(net, mats, opt, progress=True, checkpoint_path=ck, resume=True,
            on_stage=lambda rec: resumed.append(len(rec["fibres"])))
    assert len(resumed) < 4       # the resumed process alone would have no fit
    assert "left ≈" in out.getvalue()


_init = Forecast.__init__
