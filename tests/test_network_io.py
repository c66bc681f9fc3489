"""Tests of fibredyn.io: NPZ network files, VTK/PVD output, LS-DYNA keyword decks, plots."""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import re
import struct
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import meshio
import numpy as np
import pytest

from fibredyn.io.lsdyna import KeywordError, read_keyword, write_keyword
from fibredyn.io.network_file import (
    FORMAT_VERSION,
    NetworkFileError,
    load_network,
    save_network,
)
from fibredyn.io.vtk import write_network_vtu, write_pvd
from fibredyn.network.generate import generate_network
from fibredyn.network.plots import plot_network_views
from fibredyn.network.types import Network

PAN = dict(name="PAN (Table 1)", density=1.18e-6, youngs_modulus=20.77, poisson=0.3,
           yield_stress=0.46307, tangent_modulus=0.1853, failure_plastic_strain=0.69)
SOFT = dict(name="soft", density=1.0e-6, youngs_modulus=2.0, poisson=0.35,
            yield_stress=0.05, tangent_modulus=None, failure_plastic_strain=None)


@pytest.fixture(scope="module")
def net():
    return generate_network(n_fibres=12, seed=5, diameter=("lognormal", 0.6, 0.1),
                            waviness_amplitude=0.5, material={"kind": "mixture", "ids": [0, 1],
                                                             "weights": [1, 1]})


def _same(a: Network, b: Network):
    for name in ("points", "fibre_ptr", "diameter", "material", "cell", "angle"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name
    assert a.meta == b.meta


# ============================================================================= npz
def test_npz_round_trip_exact(tmp_path, net):
    path = tmp_path / "net.npz"
    save_network(path, net)
    back = load_network(path)
    _same(net, back)
    assert os.listdir(tmp_path) == ["net.npz"]  # no temporary left behind
    # compressed variant reads back identically
    save_network(tmp_path / "c.npz", net, compress=True)
    _same(net, load_network(tmp_path / "c.npz"))


def test_npz_path_used_as_given(tmp_path, net):
    save_network(tmp_path / "network.data", net)
    assert (tmp_path / "network.data").is_file()
    _same(net, load_network(tmp_path / "network.data"))


def test_save_failure_leaves_old_file(tmp_path, net):
    path = tmp_path / "net.npz"
    save_network(path, net)
    before = path.read_bytes()
    bad = Network(net.points, net.fibre_ptr, net.diameter, net.material, net.cell, net.angle,
                  {"x": object()})
    with pytest.raises(ValueError, match="meta"):
        save_network(path, bad)
    bad2 = Network(net.points, net.fibre_ptr, -net.diameter, net.material, net.cell, net.angle, {})
    with pytest.raises(ValueError, match="diameter"):
        save_network(path, bad2)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["net.npz"]


def _arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _write(path, arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _json_u8(text):
    return np.frombuffer(text.encode(), dtype=np.uint8).copy()


MUTATIONS = {
    "missing member": (lambda a: a.pop("angle_rad"), "missing members"),
    "extra member": (lambda a: a.__setitem__("evil", np.zeros(3)), "unexpected archive member"),
    "old name in a new file": (lambda a: a.__setitem__("diameter", a.pop("diameter_um")),
                               "unexpected archive member 'diameter.npy' in a version 2 file"),
    "points int": (lambda a: a.__setitem__("points_um", a["points_um"].astype(np.int64)),
                   "points_um"),
    "points float32": (lambda a: a.__setitem__("points_um", a["points_um"].astype(np.float32)),
                       "itemsize"),
    "points 2 columns": (lambda a: a.__setitem__("points_um", a["points_um"][:, :2].copy()),
                         r"points_um has shape"),
    "diameter length": (lambda a: a.__setitem__("diameter_um", a["diameter_um"][:-1].copy()),
                        "diameter_um has shape"),
    "ptr start": (lambda a: a["fibre_ptr"].__setitem__(0, 1), r"fibre_ptr\[0\]"),
    "ptr end": (lambda a: a["fibre_ptr"].__setitem__(-1, 5), r"fibre_ptr\[-1\]"),
    "ptr not monotone": (lambda a: a["fibre_ptr"].__setitem__(2, a["fibre_ptr"][1] - 1),
                         "expected >= 2"),
    "one-point fibre": (lambda a: a["fibre_ptr"].__setitem__(1, 1), "expected >= 2"),
    "nan coordinate": (lambda a: a["points_um"].__setitem__((3, 1), np.nan), "non-finite"),
    "negative diameter": (lambda a: a["diameter_um"].__setitem__(0, -0.1),
                          "diameter_um must be finite and > 0 µm"),
    "zero cell": (lambda a: a["cell_um"].__setitem__(0, 0.0), "cell_um"),
    "negative material": (lambda a: a["material"].__setitem__(0, -2), "material"),
    "inf angle": (lambda a: a["angle_rad"].__setitem__(0, np.inf), "angle_rad"),
    "foreign header": (lambda a: a.__setitem__("header", _json_u8('{"format": "other"}')),
                       "header"),
    "newer version": (lambda a: a.__setitem__(
        "header", _json_u8(f'{{"format": "fibredyn.network", "version": {FORMAT_VERSION + 1}}}')),
        "newer"),
    "meta not json": (lambda a: a.__setitem__("meta_json", _json_u8("{not json")), "meta_json"),
    "meta is a list": (lambda a: a.__setitem__("meta_json", _json_u8("[1, 2]")), "meta_json"),
    "meta bad utf8": (lambda a: a.__setitem__("meta_json", np.array([0xff, 0xfe], np.uint8)),
                      "meta_json"),
    "meta as text dtype": (lambda a: a.__setitem__("meta_json", np.array(["{}"])), "meta_json"),
}


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_npz_inconsistent_members_rejected(tmp_path, net, case):
    good = tmp_path / "good.npz"
    save_network(good, net)
    arrays = _arrays(good)
    mutate, match = MUTATIONS[case]
    mutate(arrays)
    bad = tmp_path / "bad.npz"
    _write(bad, arrays)
    with pytest.raises(NetworkFileError, match=match) as exc:
        load_network(bad)
    assert "bad.npz" in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_npz_truncated_garbage_and_foreign_files(tmp_path, net):
    good = tmp_path / "good.npz"
    save_network(good, net)
    data = good.read_bytes()
    cases = {
        "truncated.npz": data[: len(data) // 2],
        "truncated_tail.npz": data[:-30],
        "empty.npz": b"",
        "garbage.npz": bytes(range(256)) * 10,
        "pickle.npz": pickle.dumps({"points": [1, 2, 3]}),
        "npy.npz": _npy_bytes(np.zeros(3)),
        "text.npz": b"points,fibre_ptr\n1,2\n",
    }
    for name, blob in cases.items():
        (tmp_path / name).write_bytes(blob)
        with pytest.raises(NetworkFileError) as exc:
            load_network(tmp_path / name)
        assert name in str(exc.value)
    # a damaged "version needed to extract" in the central directory (the zip module
    # raises NotImplementedError for versions above 6.3; found by test_hostile_files)
    raw = bytearray(data)
    cd = raw.find(b"PK\x01\x02")
    raw[cd + 6:cd + 8] = struct.pack("<H", 64)
    (tmp_path / "version.npz").write_bytes(bytes(raw))
    with pytest.raises(NetworkFileError, match="zip file version 6.4"):
        load_network(tmp_path / "version.npz")
    # a flipped byte inside a stored member (CRC mismatch)
    raw = bytearray(data)
    i = raw.find(b"NUMPY", raw.find(b"points_um.npy")) + 200
    raw[i] ^= 0xFF
    (tmp_path / "flipped.npz").write_bytes(bytes(raw))
    with pytest.raises(NetworkFileError):
        load_network(tmp_path / "flipped.npz")
    with pytest.raises(NetworkFileError, match="does not exist"):
        load_network(tmp_path / "nope.npz")
    with pytest.raises(NetworkFileError, match="does not exist"):
        load_network(tmp_path)


def test_npz_member_names_carry_their_units(tmp_path, net):
    """Version 2 names every member with a unit by it (µm, rad); the values are the
    Network's own, unchanged (angle in rad, as Network.angle)."""
    save_network(tmp_path / "n.npz", net)
    with zipfile.ZipFile(tmp_path / "n.npz") as zf:
        assert sorted(zf.namelist()) == sorted(
            ["header.npy", "points_um.npy", "fibre_ptr.npy", "diameter_um.npy", "material.npy",
             "cell_um.npy", "angle_rad.npy", "meta_json.npy"])
    a = _arrays(tmp_path / "n.npz")
    assert json.loads(a["header"].tobytes()) == {"format": "fibredyn.network", "version": 2}
    assert FORMAT_VERSION == 2
    for member, attr in (("points_um", "points"), ("diameter_um", "diameter"),
                         ("cell_um", "cell"), ("angle_rad", "angle")):
        assert a[member].tobytes() == getattr(net, attr).tobytes(), member


def _as_version_1(arrays):
    """The arrays of a version 2 file as a version 1 file held them (no units in the
    names, the same values)."""
    old = {MEMBER_NAMES_V1.get(k, k): v for k, v in arrays.items()}
    old["header"] = _json_u8('{"format": "fibredyn.network", "version": 1}')
    return old


MEMBER_NAMES_V1 = {"points_um": "points", "diameter_um": "diameter", "cell_um": "cell",
                   "angle_rad": "angle"}


def test_npz_version_1_files_are_still_read(tmp_path, net):
    save_network(tmp_path / "new.npz", net)
    _write(tmp_path / "old.npz", _as_version_1(_arrays(tmp_path / "new.npz")))
    _same(net, load_network(tmp_path / "old.npz"))
    # the network of tests/data, written by the first version, reads and re-saves exactly
    data = Path(__file__).parent / "data" / "deposited_40um_6fibres_seed2.npz"
    with zipfile.ZipFile(data) as zf:
        assert "points.npy" in zf.namelist()  # a version 1 file
    first = load_network(data)
    save_network(tmp_path / "again.npz", first)
    _same(first, load_network(tmp_path / "again.npz"))


@pytest.mark.parametrize("mutate, match", [
    (lambda a: a.__setitem__("points_um", a.pop("points")),
     "unexpected archive member 'points_um.npy' in a version 1 file"),
    (lambda a: a.__setitem__("diameter", a["diameter"][:-1].copy()), "diameter has shape"),
    (lambda a: a.pop("angle"), r"missing members \['angle'\]"),
])
def test_npz_version_1_problems_name_its_members(tmp_path, net, mutate, match):
    save_network(tmp_path / "new.npz", net)
    old = _as_version_1(_arrays(tmp_path / "new.npz"))
    mutate(old)
    _write(tmp_path / "old.npz", old)
    with pytest.raises(NetworkFileError, match=match):
        load_network(tmp_path / "old.npz")


def _npy_bytes(arr, allow_pickle=False):
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=allow_pickle)
    return buf.getvalue()


def test_npz_pickled_object_member_rejected(tmp_path, net):
    good = tmp_path / "good.npz"
    save_network(good, net)
    bad = tmp_path / "obj.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            if item.filename == "meta_json.npy":
                zout.writestr(item.filename,
                              _npy_bytes(np.array([{"a": 1}], dtype=object), allow_pickle=True))
            else:
                zout.writestr(item.filename, zin.read(item.filename))
    with pytest.raises(NetworkFileError, match="dtype"):
        load_network(bad)


def test_npz_hostile_header_does_not_allocate(tmp_path, net):
    """A member whose .npy header claims a huge shape is refused before reading."""
    good = tmp_path / "good.npz"
    save_network(good, net)
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10000000000000, 3), }"
    header += " " * (118 - len(header)) + "\n"
    blob = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + b"\0" * 64
    bad = tmp_path / "huge.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, blob if item.filename == "points_um.npy"
                          else zin.read(item.filename))
    with pytest.raises(NetworkFileError, match="points_um"):
        load_network(bad)
    # a header that is consistent in size but lies about the shape is also caught
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 3), }"
    header += " " * (118 - len(header)) + "\n"
    blob = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + b"\0" * 8
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, blob if item.filename == "points_um.npy"
                          else zin.read(item.filename))
    with pytest.raises(NetworkFileError, match="truncated"):
        load_network(bad)


# ============================================================================= vtk
def test_vtu_written_and_read_back(tmp_path, net):
    path = tmp_path / "net.vtu"
    E = net.n_points - net.n_fibres
    strain = np.linspace(0, 1, E)
    write_network_vtu(path, net, cell_data={"strain": strain},
                      point_data={"u": np.ones((net.n_points, 3))})
    assert os.listdir(tmp_path) == ["net.vtu"]
    m = meshio.read(path)
    np.testing.assert_array_equal(m.points, net.points)
    assert len(m.cells) == 1 and m.cells[0].type == "line"
    np.testing.assert_array_equal(m.cells[0].data, net.segments())
    np.testing.assert_array_equal(m.cell_data["fibre_id"][0], net.segment_fibre())
    np.testing.assert_array_equal(m.cell_data["material"][0], net.material[net.segment_fibre()])
    np.testing.assert_allclose(m.cell_data["strain"][0], strain)
    np.testing.assert_array_equal(m.point_data["u"], 1.0)
    write_network_vtu(tmp_path / "ascii.vtu", net, binary=False)
    assert meshio.read(tmp_path / "ascii.vtu").cells[0].data.shape == (E, 2)


def test_vtu_default_point_data_is_the_diameter(tmp_path, net):
    write_network_vtu(tmp_path / "n.vtu", net)
    m = meshio.read(tmp_path / "n.vtu")
    assert set(m.point_data) == {"diameter_um", "radius_um"}  # see tests/test_paraview.py
    assert set(m.cell_data) == {"fibre_id", "material"}  # diameter_um: point data


def test_vtu_bad_data_rejected(tmp_path, net):
    with pytest.raises(ValueError, match="cell_data"):
        write_network_vtu(tmp_path / "a.vtu", net, cell_data={"x": np.zeros(3)})
    with pytest.raises(ValueError, match="point_data"):
        write_network_vtu(tmp_path / "a.vtu", net, point_data={"x": np.zeros(net.n_points + 1)})
    with pytest.raises(ValueError, match="cell_data"):
        write_network_vtu(tmp_path / "a.vtu", net, cell_data={"x": np.array(["a"] * 3)})
    assert not (tmp_path / "a.vtu").exists()
    assert os.listdir(tmp_path) == []


def test_pvd_collection(tmp_path):
    entries = [(0.0, "frame_0000.vtu"), (0.5, "frames/frame_0001.vtu"), (1e-3, "f&<.vtu")]
    write_pvd(tmp_path / "run.pvd", entries)
    root = ET.parse(tmp_path / "run.pvd").getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    ds = root.find("Collection").findall("DataSet")
    assert [(float(d.get("timestep")), d.get("file")) for d in ds] == entries
    for bad in ([(float("nan"), "a.vtu")], [(0.0, "/abs/a.vtu")], [(0.0, "../a.vtu")],
                [(0.0, "")], [("t", "a.vtu")], [(0.0,)]):
        with pytest.raises(ValueError, match="entries"):
            write_pvd(tmp_path / "bad.pvd", bad)
    assert not (tmp_path / "bad.pvd").exists()


# ============================================================================= LS-DYNA
def _blocks(text):
    """{keyword: [non-comment data lines]} (concatenated over repeats)."""
    out: dict[str, list[str]] = {}
    cur = None
    for line in text.splitlines():
        if line.startswith("$"):
            continue
        if line.startswith("*"):
            cur = line.split()[0]
            out.setdefault(cur, [])
            continue
        if cur:
            out[cur].append(line)
    return out


def _f10(line, k):
    return line[10 * k:10 * (k + 1)].strip()


def test_keyword_round_trip(tmp_path, net):
    path = tmp_path / "net.k"
    write_keyword(path, net, [PAN, SOFT])
    back = read_keyword(path)
    np.testing.assert_array_equal(back.fibre_ptr, net.fibre_ptr)
    np.testing.assert_allclose(back.points, net.points, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.diameter, net.diameter, rtol=1e-6)  # 7 significant digits
    np.testing.assert_array_equal(back.material, net.material)
    np.testing.assert_array_equal(back.cell, net.cell)
    np.testing.assert_allclose(back.angle, net.angle, atol=1e-9)
    assert back.meta["n_skipped_nodes"] == net.n_fibres  # one orientation node per fibre
    assert back.meta["lsdyna"]["pid"] == list(range(1, net.n_fibres + 1))
    # and the read-back network is a valid network file
    save_network(tmp_path / "back.npz", back)
    # without orientation nodes
    write_keyword(tmp_path / "n0.k", net, [PAN, SOFT], orientation_nodes=False)
    back0 = read_keyword(tmp_path / "n0.k")
    np.testing.assert_allclose(back0.points, net.points, atol=1e-9)
    assert back0.meta["n_skipped_nodes"] == 0


def test_keyword_deck_contents(tmp_path, net):
    path = tmp_path / "net.k"
    write_keyword(path, net, [PAN, SOFT], contact=dict(fs=1.0, fd=0.7, dc=100.0), title="my net")
    text = path.read_text()
    assert text.isascii()
    lines = text.splitlines()
    assert lines[0] == "*KEYWORD" and lines[-1] == "*END"
    assert lines[1] == "*TITLE" and lines[2] == "my net"
    assert re.search(r"^\$.*consistent", text, re.M) and "mN" in text and "GPa" in text
    b = _blocks(text)
    for kw in ("*NODE", "*PART", "*SECTION_BEAM", "*MAT_PIECEWISE_LINEAR_PLASTICITY",
               "*ELEMENT_BEAM", "*CONTACT_AUTOMATIC_GENERAL"):
        assert kw in b, kw
    # *NODE: i8, 3 × e16, i8, i8
    n0 = b["*NODE"][0]
    assert len(n0) == 72
    assert int(n0[0:8]) == 1
    np.testing.assert_allclose([float(n0[8:24]), float(n0[24:40]), float(n0[40:56])],
                               net.points[0], atol=1e-9)
    assert len(b["*NODE"]) == net.n_points + net.n_fibres
    # MAT_024, 4 cards per material
    mats = b["*MAT_PIECEWISE_LINEAR_PLASTICITY"]
    assert len(mats) == 8
    c1 = [float(_f10(mats[0], k)) for k in range(8)]
    assert c1 == [1, 1.18e-6, 20.77, 0.3, 0.46307, 0.1853, 0.69, 0.0]
    c1b = [float(_f10(mats[4], k)) for k in range(8)]
    assert c1b[0] == 2 and c1b[5] == 0.0 and c1b[6] == 1e21  # no failure -> 1e21
    # one section per distinct diameter; Hughes–Liu, circular, solid
    secs = b["*SECTION_BEAM"]
    assert len(secs) == 2 * len(np.unique(net.diameter))
    for k in range(0, len(secs), 2):
        card1, card2 = secs[k], secs[k + 1]
        assert int(_f10(card1, 1)) == 1  # ELFORM
        assert int(_f10(card1, 4)) == 1  # CST
        ts1, ts2, tt1, tt2 = (float(_f10(card2, j)) for j in range(4))
        assert ts1 == ts2 > 0 and tt1 == tt2 == 0.0
    # one part per fibre: heading + card
    parts = b["*PART"]
    assert len(parts) == 2 * net.n_fibres
    for f in range(net.n_fibres):
        card = parts[2 * f + 1]
        pid, secid, mid = (int(_f10(card, j)) for j in range(3))
        assert pid == f + 1 and mid == net.material[f] + 1
        ts1 = float(_f10(secs[2 * (secid - 1) + 1], 0))
        assert ts1 == pytest.approx(net.diameter[f], rel=1e-6)
    # elements: n3 is an orientation node, never collinear with the element
    els = b["*ELEMENT_BEAM"]
    assert len(els) == net.n_points - net.n_fibres
    nodes = {int(l[0:8]): np.array([float(l[8:24]), float(l[24:40]), float(l[40:56])])
             for l in b["*NODE"]}
    for l in els:
        eid, pid, n1, n2, n3 = (int(l[8 * j:8 * (j + 1)]) for j in range(5))
        assert n3 > net.n_points
        e = nodes[n2] - nodes[n1]
        v = nodes[n3] - nodes[n1]
        assert np.linalg.norm(np.cross(e, v)) / (np.linalg.norm(e) * np.linalg.norm(v)) > 0.05
    # contact: all parts, FS FD DC on card 2
    con = b["*CONTACT_AUTOMATIC_GENERAL"]
    assert len(con) == 3
    assert int(_f10(con[0], 2)) == 5
    assert [float(_f10(con[1], j)) for j in range(3)] == [1.0, 0.7, 100.0]


def test_keyword_material_and_contact_validation(tmp_path, net):
    p = tmp_path / "x.k"
    with pytest.raises(ValueError, match="failure_strain"):
        write_keyword(p, net, [dict(PAN, failure_strain=0.7), SOFT])
    with pytest.raises(ValueError, match="youngs_modulus"):
        write_keyword(p, net, [dict(PAN, youngs_modulus=-1.0), SOFT])
    with pytest.raises(ValueError, match=r"materials\[0\]: missing"):
        write_keyword(p, net, [{"name": "x"}, SOFT])
    with pytest.raises(ValueError, match="network.material"):
        write_keyword(p, net, [PAN])
    with pytest.raises(ValueError, match="contact"):
        write_keyword(p, net, [PAN, SOFT], contact={"mu": 0.3})
    with pytest.raises(ValueError, match="contact.fd"):
        write_keyword(p, net, [PAN, SOFT], contact={"fd": float("nan")})
    assert not p.exists()


def test_keyword_accepts_material_objects(tmp_path, net):
    class Mat:
        def __init__(self, **kw):
            self.__dict__.update(kw)
            self.hardening_table = None

        def failure_plastic_strain(self):
            return math.inf

    m = Mat(name="obj", density=1.18e-6, youngs_modulus=20.77, poisson=0.3, yield_stress=0.46,
            tangent_modulus=0.18)
    write_keyword(tmp_path / "o.k", net, [m, m])
    mats = _blocks((tmp_path / "o.k").read_text())["*MAT_PIECEWISE_LINEAR_PLASTICITY"]
    assert float(_f10(mats[0], 6)) == 1e21


HEADER = "*KEYWORD\n"
NODES = (
    "*NODE\n"
    "       1             0.0             0.0            10.0\n"
    "       2            50.0             0.0            10.0\n"
    "       3           100.0             0.0            10.0\n"
    "       4            50.0             0.0             0.0\n"
    "       5            50.0             1.0           100.0\n"
    "       6            50.0            20.0            20.0\n"
)
PART_SEC = (
    "*PART\nfibre a\n         1         1         1\n"
    "*PART\nfibre b\n         2         1         2\n"
    "*SECTION_BEAM\n         1         1       1.0         2         1\n"
    "       0.6       0.6       0.0       0.0\n"
)
ELEMS = (
    "*ELEMENT_BEAM\n"
    "       1       1       2       3       6\n"
    "       2       1       1       2       6\n"
    "       3       2       4       5       0\n"
)


def _deck(tmp_path, text, name="d.k"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_read_hand_written_deck(tmp_path):
    p = _deck(tmp_path, HEADER + NODES + PART_SEC + ELEMS + "*END\n")
    n = read_keyword(p)
    assert n.n_fibres == 2
    # part 1 ordered along the chain from the end that is an N1 (node 1), element order ignored
    np.testing.assert_array_equal(n.fibre_points(0)[:, 0], [0.0, 50.0, 100.0])
    np.testing.assert_array_equal(n.material, [0, 1])
    np.testing.assert_array_equal(n.diameter, [0.6, 0.6])
    assert n.meta["n_skipped_nodes"] == 1  # node 6 is orientation only
    np.testing.assert_array_equal(n.cell, [100.0, 100.0])  # no fibredyn-cell comment
    assert n.angle[0] == 0.0 and n.angle[1] == pytest.approx(math.pi / 2)  # x–z chord


def test_read_free_format_deck(tmp_path):
    text = (HEADER + "*NODE\n1,0.0,0.0,5.0\n2, 30.0, 0.0, 5.0\n3,60.,0.,5.d0\n"
            "*PART\nf\n7,3,2\n*SECTION_BEAM\n3,1,1.0,2,1\n0.5,0.5,0,0\n"
            "*ELEMENT_BEAM\n1,7,1,2,0\n2,7,2,3,0\n$ comment\n*END\nnonsense after end\n")
    n = read_keyword(_deck(tmp_path, text))
    np.testing.assert_array_equal(n.points[:, 0], [0.0, 30.0, 60.0])
    assert n.diameter[0] == 0.5 and n.material[0] == 1


BAD_DECKS = {
    "bad coordinate": (NODES.replace("            50.0             0.0            10.0",
                                     "            5x.0             0.0            10.0", 1)
                       + PART_SEC + ELEMS, 4, "X"),
    "python expr": (NODES.replace("           100.0", "  __import__(1)", 1) + PART_SEC + ELEMS,
                    5, "X"),
    "missing node": (NODES + PART_SEC + ELEMS.replace("       3       6\n", "      99       6\n", 1),
                     None, "undefined node 99"),
    "missing part": (NODES + PART_SEC + ELEMS.replace("       3       2       4",
                                                      "       3       9       4"), None,
                     "undefined part 9"),
    "duplicate node": (NODES + "*NODE\n       1             1.0             0.0             0.0\n"
                       + PART_SEC + ELEMS, None, "node 1 defined twice"),
    "missing section": (NODES + PART_SEC.replace("         2         1         2",
                                                 "         2         4         2") + ELEMS,
                        None, "undefined section 4"),
    "rectangular": (NODES + PART_SEC.replace("2         1\n", "2         0\n") + ELEMS, None,
                    "CST"),
    "hollow": (NODES + PART_SEC.replace("0.6       0.6       0.0", "0.6       0.6       0.2")
               + ELEMS, None, "hollow"),
    "tapered": (NODES + PART_SEC.replace("0.6       0.6", "0.6       0.4") + ELEMS, None,
                "tapered"),
    "branch": (NODES + PART_SEC + ELEMS + "*ELEMENT_BEAM\n       4       1       2       4       0\n",
               None, "branches"),
    "node shared": (NODES + PART_SEC + ELEMS + "*ELEMENT_BEAM\n       4       2       5       3       0\n",
                    None, "shared"),
    "include": ("*INCLUDE\nother.k\n" + NODES + PART_SEC + ELEMS, None, "INCLUDE"),
    "long format": ("*NODE +\n" + NODES[6:] + PART_SEC + ELEMS, None, "long"),
    "no elements": (NODES + PART_SEC, None, "no \\*ELEMENT_BEAM"),
    "part odd lines": (NODES + "*PART\nonly heading\n" + PART_SEC + ELEMS, None, "pairs"),
    "loop": (NODES + PART_SEC + ELEMS + "*ELEMENT_BEAM\n       4       1       3       1       0\n",
             None, "loop"),
    "n1 equals n2": (NODES + PART_SEC + ELEMS + "*ELEMENT_BEAM\n       4       1       3       3       0\n",
                     None, "N1 = N2"),
    "int field float": (NODES + PART_SEC + ELEMS.replace("       1       1       2",
                                                        "     1.5       1       2"), None, "EID"),
}


@pytest.mark.parametrize("case", sorted(BAD_DECKS))
def test_malformed_decks_raise_keyword_error(tmp_path, case):
    body, line_no, match = BAD_DECKS[case]
    p = _deck(tmp_path, HEADER + body + "*END\n")
    with pytest.raises(KeywordError, match=match) as exc:
        read_keyword(p)
    assert isinstance(exc.value, ValueError)
    assert "d.k" in str(exc.value)
    if line_no is not None:
        assert exc.value.line == line_no
        assert f"line {line_no}" in str(exc.value)


def test_data_before_first_keyword(tmp_path):
    p = _deck(tmp_path, "\n  \ngarbage\n" + HEADER + NODES + PART_SEC + ELEMS)
    with pytest.raises(KeywordError, match="before the first keyword") as exc:
        read_keyword(p)
    assert exc.value.line == 3


def test_read_keyword_missing_file(tmp_path):
    with pytest.raises(KeywordError, match="does not exist"):
        read_keyword(tmp_path / "none.k")


# ============================================================================= plots
def test_plot_network_views_png(tmp_path, net):
    path = tmp_path / "views.png"
    plot_network_views(net, path, title="test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.listdir(tmp_path) == ["views.png"]


# ----------------------------------------------------------------------------- network.json
def test_network_json_names_carry_units_and_old_files_still_read(tmp_path):
    import json

    from fibredyn.io.network_file import NETWORK_JSON_NAMES, network_json_record, read_network_json
    from fibredyn.network.stats import network_stats

    net = generate_network(n_fibres=6, cell=(40.0, 40.0), seed=2)
    stats = network_stats(net, np.array([[0, 1], [0, 1], [2, 3]]))
    rec = network_json_record(stats)
    assert rec["basis_weight_g_per_m2"] == stats["basis_weight"]
    assert rec["length_density_um_per_um2"] == stats["length_density"]
    assert rec["material_density_kg_per_m3"] == pytest.approx(1180.0, rel=1e-12)
    assert rec["n_fibre_pairs_in_contact"] == 2 and rec["n_contacts"] == 3
    assert not set(NETWORK_JSON_NAMES) & set(rec)
    assert network_json_record(rec) == rec  # current names pass through
    # a network.json of an earlier version (no units in the keys)
    (tmp_path / "old.json").write_text(json.dumps(stats))
    assert read_network_json(tmp_path / "old.json") == rec
    (tmp_path / "new.json").write_text(json.dumps(rec))
    assert read_network_json(tmp_path / "new.json") == rec
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(NetworkFileError, match="expected an object"):
        read_network_json(tmp_path / "bad.json")
    with pytest.raises(NetworkFileError, match="cannot be read"):
        read_network_json(tmp_path / "missing.json")
