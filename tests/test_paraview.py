"""ParaView output: the fibre diameter and radius as point data (µm) in every VTU file
(network.vtu and the frames of fields.pvd), for the Tube filter; the .pvd time is the
engineering strain (docs/paraview.md)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from types import SimpleNamespace

import meshio
import numpy as np
import pytest

from fibredyn import case as case_mod
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.io.vtk import write_network_vtu
from fibredyn.network.generate import generate_network


@pytest.fixture(scope="module")
def net():
    # lognormal diameters: every fibre has its own diameter, so a wrong mapping shows
    return generate_network(n_fibres=9, seed=11, diameter=("lognormal", 0.6, 0.15),
                            waviness_amplitude=0.5)


def _expected_point_diameter(network) -> np.ndarray:
    """Point i of fibre f has diameter[f] (written out loop by loop, not vectorised)."""
    out = np.full(network.n_points, np.nan)
    for f in range(network.n_fibres):
        for i in range(int(network.fibre_ptr[f]), int(network.fibre_ptr[f + 1])):
            out[i] = float(network.diameter[f])
    return out


def _check_diameter_point_data(mesh: meshio.Mesh, network, rtol: float = 0.0) -> None:
    """Exact for binary files; ``rtol`` for ASCII (meshio writes ~12 digits there)."""
    d = _expected_point_diameter(network)
    assert not np.isnan(d).any()
    assert len(np.unique(network.diameter)) == network.n_fibres  # the check can tell fibres apart
    np.testing.assert_allclose(mesh.point_data["diameter_um"], d, rtol=rtol, atol=0)
    np.testing.assert_allclose(mesh.point_data["radius_um"], 0.5 * d, rtol=rtol, atol=0)
    # both ends of every line cell carry the cell's diameter (a tube is one radius per fibre)
    seg = mesh.cells[0].data
    assert "diameter" not in mesh.cell_data  # the point array diameter_um holds it
    cell_d = network.diameter[network.segment_fibre()]
    for end in (0, 1):
        np.testing.assert_allclose(mesh.point_data["diameter_um"][seg[:, end]], cell_d,
                                   rtol=rtol, atol=0)


@pytest.mark.parametrize("binary", [True, False])
def test_network_vtu_has_diameter_and_radius_point_data(tmp_path, net, binary):
    p = tmp_path / "network.vtu"
    write_network_vtu(p, net, binary=binary)
    m = meshio.read(p)
    assert m.point_data["diameter_um"].dtype == np.float64
    _check_diameter_point_data(m, net, rtol=0.0 if binary else 1e-10)


def test_caller_point_data_is_added_and_can_override(tmp_path, net):
    u = np.arange(net.n_points * 3, dtype=float).reshape(-1, 3)
    r = np.full(net.n_points, 7.0)
    write_network_vtu(tmp_path / "a.vtu", net, point_data={"displacement": u, "radius_um": r})
    m = meshio.read(tmp_path / "a.vtu")
    np.testing.assert_array_equal(m.point_data["displacement"], u)
    np.testing.assert_array_equal(m.point_data["radius_um"], 7.0)
    np.testing.assert_array_equal(m.point_data["diameter_um"], _expected_point_diameter(net))


def test_every_frame_of_the_series_has_the_point_data_and_time_is_strain(tmp_path, net):
    """fields_XXXX.vtu written by the run pipeline (case._vtk_series) from snapshots:
    each frame holds the diameter/radius point data and the cell fields the docs name,
    and the .pvd time of each frame is its engineering strain."""
    cfg = apply_overrides(CaseConfig.smoke(), {"output.vtk_frames": 3})
    strains = cfg.frame_strains()
    assert len(strains) == 3 and strains[-1] > 0
    E = net.n_points - net.n_fibres
    seg_d = net.diameter[net.segment_fibre()]
    rng = np.random.default_rng(0)
    snaps = []
    for k, s in enumerate(strains):
        active = np.ones(E, dtype=bool)
        active[:k] = False  # k broken elements in frame k
        snaps.append({"strain": s, "x": net.points + s * rng.normal(size=net.points.shape),
                      "axial_force": rng.normal(size=E), "plastic_strain": np.zeros(E),
                      "active": active, "axial_strain": np.full(E, s)})
    result = SimpleNamespace(snapshots=snaps, model=SimpleNamespace(radius=0.5 * seg_d))
    paths: dict = {}
    case_mod._vtk_series(cfg, tmp_path, net, result, paths)
    root = ET.parse(tmp_path / "fields.pvd").getroot()
    sets = root.findall("./Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == pytest.approx(strains, abs=0, rel=0)
    for k, ds in enumerate(sets):
        m = meshio.read(tmp_path / ds.get("file"))
        _check_diameter_point_data(m, net)
        np.testing.assert_array_equal(m.points, snaps[k]["x"])
        assert int(m.cell_data["broken"][0].sum()) == k
        stress = m.cell_data["axial_stress_GPa"][0]
        area = np.pi * (0.5 * seg_d) ** 2
        expect = np.where(snaps[k]["active"], snaps[k]["axial_force"] / area, 0.0)
        np.testing.assert_allclose(stress, expect, rtol=1e-12)
        for name in ("axial_force_mN", "plastic_strain", "axial_strain"):
            assert name in m.cell_data, name
        np.testing.assert_allclose(m.point_data["displacement_um"], snaps[k]["x"] - net.points)


def test_docs_name_the_arrays_as_written(tmp_path, net):
    """docs/paraview.md's tables list exactly the arrays a frame file holds."""
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "paraview.md").read_text("utf-8")
    named = set(re.findall(r"^\| `([a-z_A-Z]+)` \|", doc, flags=re.M))
    named |= set(re.findall(r"`(fibre_id|material)`", doc))
    cfg = apply_overrides(CaseConfig.smoke(), {"output.vtk_frames": 2})
    E = net.n_points - net.n_fibres
    snaps = [{"strain": s, "x": net.points, "axial_force": np.zeros(E),
              "plastic_strain": np.zeros(E), "active": np.ones(E, dtype=bool),
              "axial_strain": np.zeros(E)} for s in cfg.frame_strains()]
    result = SimpleNamespace(snapshots=snaps,
                             model=SimpleNamespace(radius=0.5 * net.diameter[net.segment_fibre()]))
    case_mod._vtk_series(cfg, tmp_path, net, result, {})
    m = meshio.read(tmp_path / "fields_0001.vtu")
    written = set(m.point_data) | set(m.cell_data)
    assert written == named, (written - named, named - written)
