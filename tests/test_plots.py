"""The pictures of one run (fibredyn.plots, case._plots / replot_run): titles with the
settings, the final state, the frame, fixed colour limits, legends off the data,
shear and biaxial labels, junction breaks, the Figs 5–6 composite.

Everything here is drawn from tiny synthetic data (no simulation), so it is fast."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection

from fibredyn import case as case_mod
from fibredyn import plots
from fibredyn.config import CaseConfig, apply_overrides, dumps_config
from fibredyn.io.network_file import save_network
from fibredyn.io.vtk import write_network_vtu, write_pvd
from fibredyn.materials import ElastoPlastic
from fibredyn.network.types import Network

PAN = ElastoPlastic.pan_table1()


# ----------------------------------------------------------------------------- data
def _network() -> Network:
    """Three straight fibres in a 40 × 40 µm cell, 4 elements each: two bridging
    the cut along x, one along z (ends on the bottom and top sides)."""
    fib = [np.array([[0.0, 0.0, 10.0], [40.0, 0.0, 30.0]]),
           np.array([[0.0, 0.6, 30.0], [40.0, 0.6, 5.0]]),
           np.array([[25.0, 1.2, 0.0], [15.0, 1.2, 40.0]])]
    pts = np.concatenate([np.linspace(a, b, 5) for a, b in fib])
    return Network(points=pts, fibre_ptr=np.array([0, 5, 10, 15]),
                   diameter=np.full(3, 0.6), material=np.zeros(3, dtype=np.int64),
                   cell=np.array([40.0, 40.0]), angle=np.array([0.46, 2.56, 1.82]))


def _snapshot(net: Network, strain: float, stress: float, broken: int = 0) -> dict:
    """The network stretched along x by ``strain`` (the moving half with it), every
    element at axial stress ``stress`` GPa; ``broken`` elements eroded."""
    x = net.points.copy()
    x0 = net.points[:, 0]
    x[:, 0] += strain * x0  # uniform stretch; the frame halves move rigidly:
    ends = np.concatenate([net.fibre_ptr[:-1], net.fibre_ptr[1:] - 1])
    x[ends, 0] = x0[ends] + np.where(x0[ends] >= 20.0, strain * 40.0, 0.0)
    n_el = net.points.shape[0] - net.n_fibres
    active = np.ones(n_el, dtype=bool)
    active[:broken] = False
    area = np.pi * 0.3**2
    return {"strain": strain, "x": x, "axial_force": np.full(n_el, stress * area),
            "active": active}


def _conn_radius(net: Network) -> tuple[np.ndarray, np.ndarray]:
    return net.segments(), np.full(net.points.shape[0] - net.n_fibres, 0.3)


def _curve(eps_end: float = 0.45, peak_at_end: bool = True, n: int = 60) -> pd.DataFrame:
    eps = np.linspace(0.0, eps_end, n)
    force = 0.2 * np.tanh(eps / 0.03) + (0.5 * eps if peak_at_end else -0.3 * eps**2)
    return pd.DataFrame({"strain": eps, "force_mN": force,
                         "breaks": (eps > 0.3).astype(int), "kinetic_nJ": 1e-4 + 0 * eps,
                         "strain_energy_nJ": eps, "plastic_work_nJ": eps**2,
                         "external_work_nJ": eps + eps**2, "energy_error": 1e-3 + 0 * eps,
                         "hermans_x": 0.1 + eps})


def _frame(net: Network, load: str = "tension", direction: str = "x") -> plots.FrameView:
    cfg = apply_overrides(CaseConfig(), {"test.load": load, "test.direction": direction})
    fv = case_mod._frame_view(cfg, net)
    assert fv is not None
    return fv


def _collections(fig) -> list[LineCollection]:
    return [c for ax in fig.axes for c in ax.collections
            if isinstance(c, LineCollection) and c.get_array() is not None]


# ----------------------------------------------------------------------------- titles
CHANGED = {"contact.mode": "bonded", "test.failure": False, "test.load": "shear",
           "network.n_fibres": 12, "test.tie": "pinned"}


def test_titles_carry_the_main_settings():
    cfg = apply_overrides(CaseConfig(), {**CHANGED, "name": "my-mat"})
    info = plots.RunInfo.from_config(cfg)
    title = plots.force_strain_figure(_curve(), info=info).axes[0].get_title()
    for word in ("my-mat", "shear", "12 fibres", "bonded contact", "fibre breaks off",
                 "pinned ends"):
        assert word in title, (word, title)
    assert "⚠" not in title
    default = plots.RunInfo.from_config(CaseConfig()).title("x")
    for word in ("paper-case-2", "tension along x", "10 fibres", "frictional contact",
                 "fibre breaks on", "clamped ends"):
        assert word in default, (word, default)


@pytest.mark.parametrize("key", list(CHANGED))
def test_a_paper_case_name_with_other_settings_is_flagged(key):
    assert plots.name_warning(CaseConfig()) is None
    assert plots.name_warning(CaseConfig.paper_case(1)) is None
    cfg = apply_overrides(CaseConfig(), {key: CHANGED[key]})
    msg = plots.name_warning(cfg)
    assert msg is not None and "paper-case-2" in msg and "set name" in msg, msg
    assert plots.name_warning(apply_overrides(cfg, {"name": "mine"})) is None
    info = plots.RunInfo.from_config(cfg, warning=msg)
    assert msg in info.title("force–strain")


def test_the_name_warning_says_what_changed():
    msg = plots.name_warning(apply_overrides(CaseConfig(), CHANGED))
    assert msg is not None
    for word in ("test shear", "contact bonded", "fibre breaks off", "fibres 12",
                 "ends pinned"):
        assert word in msg, (word, msg)
    assert "fibres 7" in plots.name_warning(CaseConfig(), n_fibres=7)


# ----------------------------------------------------------------------------- labels
def test_tension_shear_and_biaxial_have_their_own_labels():
    ten = plots.force_strain_figure(_curve(), info=plots.RunInfo()).axes[0]
    assert "engineering strain ε" in ten.get_xlabel() and "$F_x$" in ten.get_ylabel()
    sh = plots.force_strain_figure(_curve(), info=plots.RunInfo(load="shear")).axes[0]
    assert "shear strain γ" in sh.get_xlabel(), sh.get_xlabel()
    assert "shear reaction $F_z$" in sh.get_ylabel(), sh.get_ylabel()
    assert "engineering" not in sh.get_xlabel()
    z = plots.force_strain_figure(_curve(), info=plots.RunInfo(direction_deg=90.0)).axes[0]
    assert "$F_z$" in z.get_ylabel() and "L_z" in z.get_xlabel()
    c = _curve()
    c["strain_z"] = c["strain"]
    c["force_z_mN"] = 0.5 * c["force_mN"]
    fig = plots.force_strain_figure(c, info=plots.RunInfo(load="biaxial"))
    ax = fig.axes[0]
    assert "$F_x$" in ax.get_ylabel() and "$F_z$" in ax.get_ylabel()
    assert "varepsilon_x" in ax.get_xlabel() and "varepsilon_z" in ax.get_xlabel()
    ys = [line.get_ydata() for line in ax.get_lines() if len(line.get_ydata()) == len(c)]
    assert any(np.allclose(y, c["force_z_mN"]) for y in ys)  # the second force is drawn
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("$F_z$" in t for t in labels) and any("$F_x$" in t for t in labels)


def test_orientation_states_its_axis_and_spells_hermans():
    ax = plots.orientation_figure(_curve(), info=plots.RunInfo()).axes[0]
    assert "Hermans orientation parameter" in ax.get_ylabel()
    assert "Herman's" not in ax.get_ylabel()
    assert "from x" in ax.get_ylabel() and "about x (the test direction)" in ax.get_title()
    sh = plots.orientation_figure(_curve(), info=plots.RunInfo(load="shear")).axes[0]
    assert "from z" in sh.get_ylabel()


def test_every_axis_has_a_unit():
    figs = [plots.force_strain_figure(_curve(), pd.DataFrame({"strain": [0.35]})),
            plots.orientation_figure(_curve()), plots.energies_figure(_curve())]
    for fig in figs:
        for ax in fig.axes:
            for lab in (ax.get_xlabel(), ax.get_ylabel()):
                if lab:
                    assert lab.rstrip().endswith(")"), lab  # "(mN)", "(–)", "(count)"


# ----------------------------------------------------------------------------- legends
@pytest.mark.parametrize("figure", ["force_strain", "paper"])
def test_the_legend_does_not_cover_the_maximum(figure):
    net = _network()
    curve = _curve(peak_at_end=True)
    i = int(np.argmax(curve["force_mN"]))
    assert i == len(curve) - 1  # the maximum is the last point
    summary = {"max_force_mN": float(curve["force_mN"].iloc[i]),
               "strain_at_max_force": float(curve["strain"].iloc[i]), "yield_strain": 0.03}
    breaks = pd.DataFrame({"strain": [0.31, 0.4], "grip": [True, False]})
    if figure == "paper":
        conn, r = _conn_radius(net)
        fig = plots.paper_figure(curve, breaks, summary, [_snapshot(net, 0.0, 0.0)], conn,
                                 r, net.cell, info=plots.RunInfo(failure=True))
    else:
        fig = plots.force_strain_figure(curve, breaks, summary)
    fig.canvas.draw()
    ax = fig.axes[0]
    pt = ax.transData.transform((curve["strain"].iloc[i], curve["force_mN"].iloc[i]))
    legends = fig.legends + [leg for sf in fig.subfigs for leg in sf.legends]
    assert legends
    for leg in legends:
        bb = leg.get_window_extent()
        assert not bb.contains(*pt)
        assert not bb.overlaps(ax.get_window_extent())  # off the data altogether


# ----------------------------------------------------------------------------- breaks
def test_junction_breaks_get_their_own_marker_and_the_column_may_be_absent():
    curve = _curve()
    plain = plots.force_strain_figure(curve, pd.DataFrame({"strain": [0.2, 0.3]}))
    assert not any(line.get_marker() == "X" for line in plain.axes[0].get_lines())
    typed = pd.DataFrame({"strain": [0.2, 0.3, 0.35], "type": ["fibre", "junction", "junction"],
                          "grip": [False, False, False]})
    fig = plots.force_strain_figure(curve, typed)
    marks = {line.get_marker(): len(line.get_xdata()) for line in fig.axes[0].get_lines()
             if line.get_marker() in ("v", "X")}
    assert marks == {"v": 1, "X": 2}
    labels = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "junction (bond) break (2)" in labels and "fibre break (1)" in labels
    rows = [{"strain": 0.2}, {"strain": 0.3, "type": "junction"}]
    fig = plots.force_strain_figure(curve, rows)
    assert {line.get_marker() for line in fig.axes[0].get_lines()} >= {"v", "X"}


# ----------------------------------------------------------------------------- structures
def test_stress_colours_are_fixed_by_the_material():
    scale = plots.stress_scale(PAN)
    sf = float(PAN.engineering_stress(PAN.failure_strain))
    assert (scale.vmin, scale.vmax) == (-sf, sf) and abs(sf - 0.593) < 1e-3
    assert dict(scale.marks) == {r"$\sigma_y$": PAN.yield_stress, r"$\sigma_f$": sf}
    net = _network()
    conn, r = _conn_radius(net)
    lims = []
    for stresses in ((0.0, 0.1), (0.05, 0.9)):  # two "runs" of very different stress
        snaps = [_snapshot(net, 0.1 * k, s) for k, s in enumerate(stresses)]
        fig = plots.snapshots_figure(snaps, conn, r, net.cell, scale=scale, frame=_frame(net))
        cols = _collections(fig)
        assert len(cols) == len(snaps)
        lims += [c.get_clim() for c in cols]
    assert all(lim == (-sf, sf) for lim in lims), lims
    fig = plots.snapshots_figure([_snapshot(net, 0.0, 0.25)], conn, r, net.cell)  # no scale
    assert _collections(fig)[0].get_clim() == pytest.approx((-0.25, 0.25))
    assert plots.stress_scale(PAN.with_failure(None)).vmax == pytest.approx(
        1.5 * PAN.yield_stress)
    assert plots.stress_scale(ElastoPlastic.elastic(20.0)).vmax == pytest.approx(0.2)


def test_the_frame_halves_and_the_cut_are_drawn_where_the_frame_is():
    net = _network()
    fv = _frame(net)
    pieces = dict((n, pl) for n, pl in fv.pieces())
    assert set(pieces) == {"left", "right"}
    assert np.allclose(fv.cut(), [[20.0, 0.0], [20.0, 40.0]]) or \
        np.allclose(fv.cut(), [[20.0, 40.0], [20.0, 0.0]])
    snap = _snapshot(net, 0.5, 0.0)  # x scaled by 1.5: the right half moved 20 µm
    drawn = {n: (mv, pl) for n, mv, pl in fv.drawn(snap["x"])}
    assert drawn["right"][0] and not drawn["left"][0]
    assert drawn["right"][1][:, 0].max() == pytest.approx(60.0)  # 40 + 0.5 × 40
    assert drawn["left"][1][:, 0].max() == pytest.approx(20.0)
    assert drawn["left"][1][:, 0].min() == pytest.approx(0.0)
    # biaxial: four sides; along z: the cut runs across z
    assert {n for n, _ in _frame(net, "biaxial").pieces()} == {"left", "right", "bottom",
                                                               "top"}
    cz = _frame(net, direction="z").cut()
    assert np.allclose(cz[:, 1], 20.0)


def test_the_view_is_the_cell_and_frame_and_fragments_are_clipped():
    net = _network()
    conn, r = _conn_radius(net)
    snap = _snapshot(net, 0.2, 0.3)
    snap["x"][7] = [250.0, 0.6, 20.0]  # a piece that flew away
    fig = plots.snapshots_figure([snap], conn, r, net.cell, frame=_frame(net),
                                 scale=plots.stress_scale(PAN))
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    assert lo > -5.0 and hi < 60.0, (lo, hi)  # 40 µm cell, frame moved 8 µm
    assert "2 outside the view" in ax.get_title()


def _run_folder(tmp, end: float, strains=(0.0, 0.2, 0.4), snap_at=(0.0, 0.3, 0.6),
                status="finished") -> None:
    """A run folder written by hand: config, manifest, curve to ``end``, the deposited
    network and ParaView frames at ``strains``."""
    net = _network()
    cfg = apply_overrides(CaseConfig(), {"name": "hand-made", "network.n_fibres": 3,
                                         "network.cell": [40.0, 40.0],
                                         "test.snapshot_strains": list(snap_at)})
    tmp.mkdir()
    (tmp / "config.toml").write_text(dumps_config(cfg))
    (tmp / "manifest.json").write_text(json.dumps({"status": status,
                                                   "finished": status == "finished"}))
    _curve(end).to_csv(tmp / "curve.csv", index=False)
    pd.DataFrame({"strain": [0.31], "grip": [False]}).to_csv(tmp / "breaks.csv", index=False)
    (tmp / "summary.json").write_text(json.dumps({"max_force_mN": 0.3,
                                                  "strain_at_max_force": end}))
    save_network(tmp / "network.npz", net)
    entries = []
    for k, e in enumerate(strains):
        s = _snapshot(net, e, 0.4 * e, broken=int(e > 0.3))
        name = f"fields_{k:04d}.vtu"
        write_network_vtu(tmp / name, net.with_points(s["x"]),
                          cell_data={"axial_force_mN": s["axial_force"],
                                     "broken": (~s["active"]).astype(np.int64)})
        entries.append((e, name))
    write_pvd(tmp / "fields.pvd", entries)


def test_replot_shows_the_final_state_of_a_run_that_stopped_early(tmp_path):
    d = tmp_path / "run"
    _run_folder(d, end=0.4)
    paths, notes = case_mod.replot_run(d)
    for name in ("force_strain.png", "snapshots.png", "orientation.png", "energies.png",
                 "paper_figure.png", "network_views_deposited.png"):
        assert paths[name.removesuffix(".png")].stat().st_size > 5000, name
    net = _network()
    fr = case_mod._stored_frames(d, net, 0.4)
    assert fr is not None
    info = plots.RunInfo()
    snaps = fr[0].pick([0.0, 0.3, 0.6], info)
    assert [s["strain"] for s in snaps] == [0.0, 0.2, 0.4]  # 0.3 → nearest, then final
    assert snaps[-1]["label"].startswith("final state, ε = 0.4")
    assert "run ended before 0.6" in snaps[-1]["label"]
    fig = plots.snapshots_figure(snaps, *_conn_radius(net), net.cell, info=info)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert any("final state" in t and "1 eroded element" in t for t in titles), titles
    # the curve goes on beyond the last stored frame: said so
    late = case_mod._stored_frames(d, net, 0.45)[0].pick([0.0], info)
    assert "last stored frame" in late[-1]["label"]


def test_run_panels_add_the_final_state():
    net = _network()

    class Result:
        snapshots = [_snapshot(net, 0.0, 0.0), _snapshot(net, 0.6, 0.2)]

    final = _snapshot(net, 0.83, 0.1)
    snaps = case_mod._result_panels(Result(), final).pick([0.0, 0.6, 1.2], plots.RunInfo())
    assert [s["strain"] for s in snaps] == [0.0, 0.6, 0.83]
    assert "final state, ε = 0.83" in snaps[-1]["label"] and "1.2" in snaps[-1]["label"]
    # a final state next to a configured strain shows it once
    Result.snapshots.append(_snapshot(net, 0.83 - 1e-4, 0.1))
    snaps = case_mod._result_panels(Result(), final).pick([0.0, 0.6, 0.83], plots.RunInfo())
    assert [s["strain"] for s in snaps] == [0.0, 0.6, 0.83]
    assert "ended before" not in snaps[-1]["label"]
    Result.snapshots.pop()
    # a run that went past every configured strain still shows where it ended
    snaps = case_mod._result_panels(Result(), final).pick([0.0, 0.6], plots.RunInfo())
    assert snaps[-1]["strain"] == 0.83 and "ended before" not in snaps[-1]["label"]


def test_paper_figure_strains_and_composite():
    assert plots.paper_figure_strains(False) == (0.0, 0.6, 1.2)
    assert plots.paper_figure_strains(True) == (0.0, 0.5, 1.15)
    net = _network()
    conn, r = _conn_radius(net)
    snaps = [_snapshot(net, e, 0.3 * e) for e in (0.0, 0.5, 1.15)]
    fig = plots.paper_figure(_curve(1.2), None, None, snaps, conn, r, net.cell,
                             info=plots.RunInfo(failure=True), frame=_frame(net),
                             scale=plots.stress_scale(PAN))
    titles = " ".join(ax.get_title(loc=w) for ax in fig.axes for w in ("left", "center"))
    assert "(a) force–strain" in titles and "(b) ε = 0" in titles and "(d) ε = 1.15" in titles
    assert "Fig. 6" in fig.get_suptitle()
    assert any("Hermans" in ax.get_ylabel() for ax in fig.axes)
    assert len(_collections(fig)) == 3


def test_run_case_warns_when_a_paper_case_name_is_kept(monkeypatch, tmp_path):
    """The warning is recorded in the manifest before the test (fakes of the
    deposition and of a test that stops at once)."""
    from types import SimpleNamespace

    import fibredyn.procedures.deposit as dep_mod
    import fibredyn.procedures.tensile as ten_mod

    def fake(*a, **k):
        raise ValueError("stop here")

    monkeypatch.setattr(ten_mod, "tensile_test", fake)
    monkeypatch.setattr(dep_mod, "deposit", lambda net, *a, **k: SimpleNamespace(
        network=net, n_steps=0, n_contacts=0, sim_time=0.0, max_penetration=0.0,
        not_at_rest=None, rest_warning=lambda: None))
    cfg = apply_overrides(CaseConfig.smoke(), {"name": "paper-case-2", "output.plots": False,
                                               "output.vtk_frames": 0})
    with pytest.warns(UserWarning, match="named 'paper-case-2'"), \
            pytest.raises(ValueError, match="stop here"):
        case_mod.run_case(cfg, tmp_path / "run")
    m = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert any("named 'paper-case-2'" in w and "fibres 4" in w for w in m["warnings"])
