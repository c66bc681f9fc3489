"""The whole tensile test as an LS-DYNA deck (fibredyn.io.lsdyna.write_tensile_deck).

The deck is read back by a small keyword reader written here, independent of the
package's ``read_keyword``: it knows the card layout (field widths) of every keyword
the deck should contain, checks that every data line sits exactly in those columns,
and returns the parsed numbers. The expectations (frame halves, end time, motion,
friction) are computed from the network and the configuration directly, and the
frame parts and motion are also compared with those the package's own
``tensile_test`` builds.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from fibredyn import case as case_mod
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.contact.settings import ContactConfig
from fibredyn.io.lsdyna import read_keyword, write_keyword, write_tensile_deck

# ============================================================================ the reader
_INT = re.compile(r"^[+-]?\d+$")
_REAL = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

# card layouts: keyword -> list of (widths, kinds) per card; kinds: i int, r real, a text.
# A card list ending in "..." repeats its last card to the end of the block.
_R10 = lambda n: ((10,) * n, "r" * n)  # noqa: E731
_LAYOUT = {
    "*NODE": [((8, 16, 16, 16, 8, 8), "irrrii"), "..."],
    "*MAT_PIECEWISE_LINEAR_PLASTICITY": [((10,) * 8, "irrrrrrr"), ((10,) * 5, "rriir"),
                                         _R10(8), _R10(8)],
    "*SECTION_BEAM": [((10,) * 7, "iiriirr"), _R10(6)],
    "*ELEMENT_BEAM": [((8,) * 5, "iiiii"), "..."],
    "*CONSTRAINED_NODAL_RIGID_BODY": [((10,) * 7, "iiiiiii")],
    "*BOUNDARY_PRESCRIBED_MOTION_RIGID": [((10,) * 8, "iiiirirr"), "..."],
    "*BOUNDARY_PRESCRIBED_MOTION_NODE": [((10,) * 8, "iiiirirr"), "..."],
    "*CONTACT_AUTOMATIC_GENERAL": [((10,) * 8, "iiiiiiii"), ((10,) * 8, "rrrrrirr"), _R10(8)],
    "*CONTROL_TERMINATION": [((10,) * 5, "rirrr")],
    "*CONTROL_TIMESTEP": [((10,) * 8, "rrirriii")],
    "*CONTROL_ENERGY": [((10,) * 4, "iiii")],
    "*DAMPING_GLOBAL": [((10,) * 2, "ir")],
    "*DATABASE_BINARY_D3PLOT": [((10,), "r")],
    "*DATABASE_GLSTAT": [((10,) * 2, "ri")],
    "*DATABASE_BNDOUT": [((10,) * 2, "ri")],
    "*DATABASE_RBDOUT": [((10,) * 2, "ri")],
    "*DATABASE_NODFOR": [((10,) * 2, "ri")],
    "*DATABASE_NODAL_FORCE_GROUP": [((10,) * 2, "ii"), "..."],
}
REQUIRED = ("*KEYWORD", "*TITLE", "*NODE", "*MAT_PIECEWISE_LINEAR_PLASTICITY",
            "*INTEGRATION_BEAM", "*SECTION_BEAM", "*PART", "*ELEMENT_BEAM", "*SET_NODE_LIST",
            "*DEFINE_CURVE", "*CONTACT_AUTOMATIC_GENERAL",
            "*CONTROL_TERMINATION", "*CONTROL_TIMESTEP", "*DATABASE_BINARY_D3PLOT",
            "*DATABASE_GLSTAT", "*DATABASE_BNDOUT", "*DATABASE_NODFOR",
            "*DATABASE_NODAL_FORCE_GROUP", "*END")


def _card(text: str, widths, kinds, where: str) -> list:
    """Fixed-format card: every field in its own columns (right-justified, a blank in
    its first column so that neighbours never touch), nothing beyond the last one."""
    assert "," not in text and "\t" not in text, f"{where}: not fixed format: {text!r}"
    assert len(text) <= sum(widths), f"{where}: {len(text)} columns > {sum(widths)}: {text!r}"
    out, pos = [], 0
    for w, k in zip(widths, kinds, strict=True):
        field = text[pos:pos + w]
        pos += w
        if not field.strip():
            out.append(None)
            continue
        assert len(field) == w and field[0] == " ", f"{where}: field {field!r} fills its {w} columns"
        s = field.strip()
        if k == "i":
            assert _INT.match(s), f"{where}: {s!r} is not an integer"
            out.append(int(s))
        elif k == "r":
            assert _REAL.match(s), f"{where}: {s!r} is not a real"
            out.append(float(s))
        else:
            out.append(s)
    return out


def read_deck(path) -> dict[str, list]:
    """keyword -> list of blocks; a block is the list of its parsed cards (lists)."""
    blocks: dict[str, list] = {}
    cur = None
    lines = path.read_text(encoding="ascii").splitlines()
    assert lines[0] == "*KEYWORD" and lines[-1] == "*END"
    too_long = [ln for ln, t in enumerate(lines, start=1) if len(t) > 80]
    assert not too_long, f"lines longer than 80 columns: {too_long[:5]}"
    raw: list[tuple[str, list[tuple[int, str]]]] = []
    for ln, text in enumerate(lines, start=1):
        if text.startswith("$"):
            continue
        if text.startswith("*"):
            cur = []
            raw.append((text.strip(), cur))
        else:
            assert cur is not None, f"line {ln}: data before a keyword"
            cur.append((ln, text))
    for kw, data in raw:
        blocks.setdefault(kw, []).append(_parse_block(kw, data))
    return blocks


def _parse_block(kw: str, data: list[tuple[int, str]]) -> list:
    if kw in ("*KEYWORD", "*END"):
        assert not data
        return []
    if kw == "*TITLE":
        assert len(data) == 1 and len(data[0][1]) <= 80
        return [data[0][1]]
    if kw == "*PART":
        assert len(data) % 2 == 0
        return [_card(data[k + 1][1], (10,) * 8, "i" * 8, f"line {data[k + 1][0]}")
                for k in range(0, len(data), 2)]
    if kw == "*SET_NODE_LIST":
        head = _card(data[0][1], (10,) * 5, "irrrr", f"line {data[0][0]}")
        ids = [i for ln, t in data[1:] for i in _card(t, (10,) * 8, "i" * 8, f"line {ln}")
               if i is not None]
        return [head, ids]
    if kw == "*DEFINE_CURVE":
        head = _card(data[0][1], (10,) * 7, "iirrrri", f"line {data[0][0]}")
        pts = [_card(t, (20, 20), "rr", f"line {ln}") for ln, t in data[1:]]
        return [head, pts]
    if kw == "*INTEGRATION_BEAM":
        head = _card(data[0][1], (10,) * 4, "iiri", f"line {data[0][0]}")
        pts = [_card(t, (10,) * 4, "rrri", f"line {ln}") for ln, t in data[1:]]
        assert len(pts) == head[1]
        return [head, pts]
    layout = _LAYOUT[kw]
    cards = []
    for k, (ln, t) in enumerate(data):
        spec = layout[k] if k < len(layout) and layout[k] != "..." else None
        if spec is None:
            assert layout[-1] == "...", f"{kw}: line {ln}: more cards than the keyword has"
            spec = layout[-2]
        cards.append(_card(t, spec[0], spec[1], f"{kw} line {ln}"))
    if layout[-1] != "...":
        assert len(cards) == len(layout), f"{kw}: {len(cards)} cards, expected {len(layout)}"
    return cards


def _interp(points, t):
    a = np.array([p[0] for p in points])
    o = np.array([p[1] for p in points])
    assert (np.diff(a) > 0).all()
    return float(np.interp(t, a, o))


# ============================================================================ fixtures
_OVERRIDES = {"contact.fs": 0.8, "contact.fd": 0.55, "contact.dc": 42.0,
              "contact.penalty_scale": 1.5, "test.safety": 0.7, "test.max_strain": 0.3,
              "test.strain_rate": 0.2, "test.ramp_strain": 0.01}


def _case(**extra):
    return apply_overrides(CaseConfig.smoke(), {**_OVERRIDES, **extra})


@pytest.fixture(scope="module")
def net():
    return CaseConfig.smoke().generate_network()  # 4 fibres; stands for the deposited network


def _ends(net):
    ptr = net.fibre_ptr
    return np.array([i for f in range(net.n_fibres) for i in (ptr[f], ptr[f + 1] - 1)])


def _write(tmp_path, net, cfg, name="tensile_test.k", **kw):
    p = tmp_path / name
    plan = write_tensile_deck(p, net, cfg.to_materials(), cfg.to_tensile_options(), **kw)
    return p, plan, read_deck(p)


def _frame(deck, F: int) -> dict[int, dict]:
    """Frame parts by node-set id: ``{"nodes": NIDs, "pid": CNRB PID or None,
    "motion": {DOF code: (VAD, LCID)}}``. A part of one end node has no rigid body
    and its motion is prescribed on the node itself."""
    sets = {b[0][0]: b[1] for b in deck["*SET_NODE_LIST"]}
    parts = {sid: {"nodes": ids, "pid": None, "motion": {}} for sid, ids in sets.items()}
    by_pid = {}
    for b in deck.get("*CONSTRAINED_NODAL_RIGID_BODY", []):
        pid, cid, nsid = b[0][:3]
        assert cid == 0 and pid > F and pid not in by_pid and parts[nsid]["pid"] is None
        parts[nsid]["pid"] = pid
        by_pid[pid] = nsid
    by_node = {ids[0]: sid for sid, ids in sets.items() if len(ids) == 1}
    for kw, index in (("*BOUNDARY_PRESCRIBED_MOTION_RIGID", by_pid),
                      ("*BOUNDARY_PRESCRIBED_MOTION_NODE", by_node)):
        for b in deck.get(kw, []):
            for ident, dof, vad, lcid, sf, *_ in b:
                m = parts[index[ident]]["motion"]
                assert sf == 1.0 and dof not in m
                m[dof] = (vad, lcid)
    for sid, part in parts.items():
        assert (part["pid"] is None) == (len(part["nodes"]) == 1), sid
        assert set(part["motion"]) == {1, 2, 3, 5, 6, 7}, sid  # every DOF prescribed
        assert all(vad == 2 for vad, _ in part["motion"].values())  # displacement
    return parts


def _curves(deck):
    return {b[0][0]: b[1] for b in deck["*DEFINE_CURVE"]}


# ============================================================================ tests
def test_tension_deck_cards_counts_and_network(tmp_path, net):
    cfg = _case()
    p, plan, deck = _write(tmp_path, net, cfg)
    for kw in REQUIRED:
        assert kw in deck, kw
    for kw in ("*KEYWORD", "*TITLE", "*ELEMENT_BEAM", "*NODE", "*CONTROL_TERMINATION",
               "*CONTROL_TIMESTEP", "*CONTACT_AUTOMATIC_GENERAL", "*END"):
        assert len(deck[kw]) == 1, kw
    # nodes: the network's points first (NID = index + 1), then constrained N3 nodes
    nodes = deck["*NODE"][0]
    nid = [c[0] for c in nodes]
    assert nid == list(range(1, len(nodes) + 1))
    xyz = np.array([c[1:4] for c in nodes])
    np.testing.assert_allclose(xyz[:net.n_points], net.points, rtol=1e-12, atol=1e-12)
    assert all(c[4] == 0 and c[5] == 0 for c in nodes[:net.n_points])
    assert all(c[4] == 7 and c[5] == 7 for c in nodes[net.n_points:])
    # elements: one beam per segment, PID = fibre + 1, N3 = an orientation node
    elems = deck["*ELEMENT_BEAM"][0]
    seg = net.segments()
    assert len(elems) == seg.shape[0] == net.n_points - net.n_fibres
    conn = np.array([c[2:4] for c in elems]) - 1
    np.testing.assert_array_equal(conn, seg)
    np.testing.assert_array_equal([c[1] for c in elems], net.segment_fibre() + 1)
    assert all(c[4] > net.n_points for c in elems)
    # parts: one per fibre, all of them on sections with a user circular rule
    parts = [c for b in deck["*PART"] for c in b]
    assert [c[0] for c in parts] == list(range(1, net.n_fibres + 1))
    rules = {b[0][0]: b for b in deck["*INTEGRATION_BEAM"]}
    for b in deck["*SECTION_BEAM"]:
        (secid, elform, shrf, irid, cst, *_), (ts1, ts2, tt1, tt2, *_) = b
        assert elform == 1 and cst == 2 and irid == -secid
        assert ts1 == ts2 == tt1 == tt2 == 0.6
        nu = cfg.material.poisson
        assert shrf == pytest.approx(6 * (1 + nu) / (7 + 6 * nu), rel=1e-6)
        head, pts = rules[-irid]
        assert head[3] == 0 and head[2] == pytest.approx(math.pi / 4, rel=1e-6)
        s, t, wf = (np.array([q[i] for q in pts]) for i in range(3))
        assert len(pts) == cfg.section.n_rings * cfg.section.n_angles
        assert (s**2 + t**2 < 1).all()
        # the rule integrates the section: Σ WF = 1, Σ WF s² = I/(A r²) = 1/4
        assert wf.sum() == pytest.approx(1.0, abs=1e-5)
        assert (wf * s**2).sum() == pytest.approx(0.25, abs=1e-5)
        assert (wf * t**2).sum() == pytest.approx(0.25, abs=1e-5)
    # material: MAT_024 with the case's values; FAIL = effective plastic strain at failure
    mat = deck["*MAT_PIECEWISE_LINEAR_PLASTICITY"][0][0]
    m = cfg.to_materials()[0]
    assert mat[0] == 1
    for got, want in zip(mat[1:7], (m.density, m.youngs_modulus, m.poisson, m.yield_stress,
                                    m.tangent_modulus, m.failure_plastic_strain()), strict=True):
        assert got == pytest.approx(want, rel=1e-6)
    # the package's reader still reads the network part back
    back = read_keyword(p)
    assert back.n_fibres == net.n_fibres
    np.testing.assert_array_equal(back.fibre_ptr, net.fibre_ptr)
    np.testing.assert_allclose(back.points, net.points, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(back.diameter, net.diameter)
    np.testing.assert_array_equal(back.cell, net.cell)


def test_tension_frame_motion_contact_control(tmp_path, net):
    cfg = _case()
    _, plan, deck = _write(tmp_path, net, cfg)
    Lx = float(net.cell[0])
    F = net.n_fibres
    # the frame cut at x = Lx/2: the rigid parts hold exactly the tied end nodes
    ends = _ends(net)
    left = sorted(int(i) + 1 for i in ends if net.points[i, 0] < 0.5 * Lx)
    right = sorted(int(i) + 1 for i in ends if net.points[i, 0] >= 0.5 * Lx)
    assert left and right and len(left) + len(right) == 2 * F
    frame = _frame(deck, F)
    assert set(frame) == {1, 2}
    assert sorted(frame[1]["nodes"]) == left and sorted(frame[2]["nodes"]) == right
    # the tension network has nodal rigid bodies on both halves (PIDs after the fibres')
    assert "*CONSTRAINED_NODAL_RIGID_BODY" in deck and "*BOUNDARY_PRESCRIBED_MOTION_RIGID" in deck
    assert {frame[1]["pid"], frame[2]["pid"]} == {F + 1, F + 2}
    # end time and loading from the configuration: v = rate·Lx, ramp over ramp_strain
    v = cfg.test.frame_speed(Lx)
    assert v == pytest.approx(cfg.test.strain_rate * Lx)
    t_ramp = cfg.test.ramp_strain * Lx / v
    t_end = cfg.test.max_strain * Lx / v + 0.5 * t_ramp
    (endtim, *_), = deck["*CONTROL_TERMINATION"][0]
    assert endtim == pytest.approx(t_end, rel=1e-6)  # 10 columns: ~7 digits
    curves = _curves(deck)
    zero = {lc for sid in frame for dof, (_, lc) in frame[sid]["motion"].items()
            if not (sid == 2 and dof == 1)}
    assert len(zero) == 1
    assert all(o == 0.0 for _, o in curves[zero.pop()])
    pull = curves[frame[2]["motion"][1][1]]
    assert _interp(pull, endtim) == pytest.approx(cfg.test.max_strain * Lx, rel=1e-6)
    assert _interp(pull, 0.0) == 0.0
    # smooth start: the mean speed over the first half of the ramp is well below v
    assert _interp(pull, 0.5 * t_ramp) / (0.5 * t_ramp) < 0.5 * v
    # after the ramp the speed is v
    a, b = t_ramp, 0.5 * (t_ramp + t_end)
    assert (_interp(pull, b) - _interp(pull, a)) / (b - a) == pytest.approx(v, rel=1e-9)
    # contact: friction and penalty scale of the configuration
    c = deck["*CONTACT_AUTOMATIC_GENERAL"][0]
    assert c[0][:4] == [0, 0, 5, 0]
    assert c[1][:3] == [0.8, 0.55, 42.0]
    assert c[2][:2] == [1.5, 1.5]
    # time step: TSSFAC = the safety factor, no mass scaling
    ts = deck["*CONTROL_TIMESTEP"][0][0]
    assert ts[1] == 0.7 and ts[4] == 0.0
    # output: d3plot frames, histories at the curve's resolution, force groups = the sets
    assert deck["*DATABASE_BINARY_D3PLOT"][0][0][0] == pytest.approx(t_end / 50, rel=1e-5)
    dt = t_end / cfg.test.output_points
    for kw in ("*DATABASE_GLSTAT", "*DATABASE_BNDOUT", "*DATABASE_NODFOR"):
        assert deck[kw][0][0][0] == pytest.approx(dt, rel=1e-5), kw
    assert sorted(c[0] for b in deck["*DATABASE_NODAL_FORCE_GROUP"] for c in b) == [1, 2]
    assert "*DAMPING_GLOBAL" not in deck


class _Stop(Exception):
    pass


@pytest.mark.parametrize("rate", [0.2, None], ids=["rate0.2", "default"])
@pytest.mark.parametrize("load", ["tension", "shear", "biaxial"])
def test_frame_parts_and_motion_are_the_packages(tmp_path, net, load, rate):
    """The deck's frame parts and motion curves equal those tensile_test itself builds
    (its RigidBody constraints, taken at the first output, before any real stepping),
    at a pinned rate and at the default (here, in a cell under 100 µm, 0.2 /µs)."""
    from fibredyn.bc import RigidBody
    from fibredyn.procedures.tensile import STUDIED_STRAIN_RATE, tensile_test

    cfg = _case(**{"test.load": load, "test.strain_rate": rate})
    _, plan, deck = _write(tmp_path, net, cfg)
    Lx = float(net.cell[0])
    assert Lx != 100.0
    v = (STUDIED_STRAIN_RATE if rate is None else rate) * Lx
    assert cfg.test.frame_speed(Lx) == pytest.approx(v)
    t_ramp = cfg.test.ramp_strain * Lx / v
    (endtim, *_), = deck["*CONTROL_TERMINATION"][0]
    assert endtim == pytest.approx(cfg.test.max_strain * Lx / v + 0.5 * t_ramp, rel=1e-6)
    seen = {}

    def grab(sim, row):
        seen.update({c.name: c for c in sim.constraints if isinstance(c, RigidBody)})
        raise _Stop

    with pytest.raises(_Stop):
        tensile_test(net, cfg.to_materials(), cfg.to_tensile_options(), on_output=grab)
    frame, curves = _frame(deck, net.n_fibres), _curves(deck)
    assert sorted(seen) == sorted(part.name for part in plan.parts)
    for k, part in enumerate(plan.parts):
        rb, fp = seen[part.name], frame[k + 1]
        assert sorted(fp["nodes"]) == sorted(int(i) + 1 for i in rb.nodes), part.name
        assert set(rb.prescribed) == {0, 1, 2, 3, 4, 5}
        moved = sorted(rb.displacement)
        assert moved == ([] if part.dof is None else [part.dof]), part.name
        for dof in moved:
            u = rb.displacement[dof]
            for t, o in curves[fp["motion"][dof + 1][1]]:  # DOF code = index + 1 (x, z)
                assert o == pytest.approx(u(t), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("load", ["shear", "biaxial"])
def test_shear_and_biaxial_frames(tmp_path, net, load):
    cfg = _case(**{"test.load": load})
    _, plan, deck = _write(tmp_path, net, cfg)
    F = net.n_fibres
    Lx, Lz = (float(v) for v in net.cell)
    frame, curves = _frame(deck, F), _curves(deck)
    (endtim, *_), = deck["*CONTROL_TERMINATION"][0]
    moving = {sid: [(dof, lc) for dof, (_, lc) in part["motion"].items()
                    if any(o != 0 for _, o in curves[lc])] for sid, part in frame.items()}
    ends = _ends(net)
    if load == "shear":
        assert len(frame) == 2 and moving[1] == []
        assert [d for d, _ in moving[2]] == [3]  # the right half moves in z
        assert _interp(curves[moving[2][0][1]], endtim) == pytest.approx(
            cfg.test.max_strain * Lx, rel=1e-6)
        return
    # biaxial: four sides, each end on its nearest side; right pulled in x, top in z
    p = net.points[ends]
    side = np.argmin(np.abs(np.stack([p[:, 0], Lx - p[:, 0], p[:, 2], Lz - p[:, 2]], 1)), 1)
    assert len(frame) == 4
    want = {name: sorted(int(i) + 1 for i in ends[side == k])
            for k, name in enumerate(("left", "right", "bottom", "top"))}
    by_name = {part.name: k + 1 for k, part in enumerate(plan.parts)}
    for name, ids in want.items():
        assert sorted(frame[by_name[name]]["nodes"]) == ids, name
    assert moving[by_name["left"]] == [] and moving[by_name["bottom"]] == []
    (dx, lx), = moving[by_name["right"]]
    (dz, lz), = moving[by_name["top"]]
    assert (dx, dz) == (1, 3)
    assert _interp(curves[lx], endtim) == pytest.approx(cfg.test.max_strain * Lx, rel=1e-6)
    assert _interp(curves[lz], endtim) == pytest.approx(cfg.test.max_strain * Lz, rel=1e-6)
    # this network has a side with a single end: it is prescribed on the node itself
    assert any(len(part["nodes"]) == 1 for part in frame.values())
    assert "*BOUNDARY_PRESCRIBED_MOTION_NODE" in deck


def test_options_mapped_or_refused(tmp_path, net):
    # frictionless: zero friction; mass scaling and damping; no failure
    cfg = _case(**{"contact.mode": "frictionless", "test.target_dt": 2e-4, "test.damping": 0.05,
                   "test.failure": False})
    _, _, deck = _write(tmp_path, net, cfg)
    assert deck["*CONTACT_AUTOMATIC_GENERAL"][0][1][:3] == [0.0, 0.0, 0.0]
    ts = deck["*CONTROL_TIMESTEP"][0][0]
    assert ts[4] == pytest.approx(-2e-4 / 0.7, rel=1e-3)  # TSSFAC·|DT2MS| = target_dt (4 digits)
    assert deck["*DAMPING_GLOBAL"][0][0] == [0, 0.05]
    assert deck["*MAT_PIECEWISE_LINEAR_PLASTICITY"][0][0][6] == 1e21
    # no contact at all (set on the options: an override "none" reads as None)
    cfg = _case()
    opts = cfg.to_tensile_options().replace(contact=ContactConfig(mode="none"))
    write_tensile_deck(tmp_path / "n.k", net, cfg.to_materials(), opts)
    deck = read_deck(tmp_path / "n.k")
    assert "*CONTACT_AUTOMATIC_GENERAL" not in deck
    # adhesion has no card: the deck says it is left out
    _write(tmp_path, net, _case(**{"contact.work_of_adhesion_J_per_m2": 0.1}), "a.k")
    assert "Adhesion (W = 0.0001 mN/um) is not written" in \
        (tmp_path / "a.k").read_text()
    assert "Adhesion" not in (tmp_path / "n.k").read_text()
    # bonded crossings cannot be written: a clear error naming the field, no file
    with pytest.raises(ValueError, match=r"test\.contact = 'bonded'"):
        _write(tmp_path, net, _case(**{"contact.mode": "bonded"}), "b.k")
    assert not (tmp_path / "b.k").exists()


def test_network_only_deck_unchanged_by_the_option(tmp_path, net):
    """output.lsdyna (network.k, network only) keeps working and has no test cards."""
    cfg = _case()
    write_keyword(tmp_path / "network.k", net, cfg.to_materials())
    deck = read_deck(tmp_path / "network.k")
    assert "*CONSTRAINED_NODAL_RIGID_BODY" not in deck and "*CONTROL_TERMINATION" not in deck
    assert all(b[0][4] == 1 for b in deck["*SECTION_BEAM"])  # CST = 1, standard rule
    assert read_keyword(tmp_path / "network.k").n_fibres == net.n_fibres


@pytest.mark.parametrize("flags", [(True, True), (True, False), (False, True)])
def test_run_folder_decks_follow_the_output_options(tmp_path, net, flags):
    lsdyna, deck = flags
    cfg = _case(**{"output.lsdyna": lsdyna, "output.lsdyna_deck": deck, "output.plots": False})
    paths: dict = {}
    warnings: list = []
    case_mod._network_outputs(cfg, tmp_path, net, {}, paths, warnings.append)
    assert (tmp_path / "network.k").exists() == lsdyna
    assert (tmp_path / "tensile_test.k").exists() == deck
    assert ("tensile_test_k" in paths) == deck and not warnings
    if deck:
        assert read_deck(tmp_path / "tensile_test.k")["*TITLE"][0] == [f"fibredyn {cfg.name}"]


def test_run_folder_bonded_contact_warns_instead(tmp_path, net):
    cfg = _case(**{"contact.mode": "bonded", "output.plots": False})
    warnings: list = []
    case_mod._network_outputs(cfg, tmp_path, net, {}, {}, warnings.append)
    assert not (tmp_path / "tensile_test.k").exists()
    assert any("tensile_test.k not written" in w and "bonded" in w for w in warnings)


def test_option_in_the_init_template():
    from fibredyn.config import default_config_text

    text = default_config_text()
    assert "lsdyna_deck = true" in text and "lsdyna = true" in text
    with pytest.raises(Exception, match="lsdyna_deck"):
        apply_overrides(CaseConfig.smoke(), {"output.lsdyna_deck": "yes"})


def test_docs_list_every_card_of_the_deck(tmp_path, net):
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "lsdyna.md").read_text("utf-8")
    _, _, deck = _write(tmp_path, net, _case(**{"test.damping": 0.1}))
    for kw in set(deck) - {"*END"}:
        # a card is named in full, or as a variant of the card before it (`_BNDOUT`)
        assert kw in doc or f"`_{kw.rsplit('_', 1)[-1]}`" in doc, kw


def test_deck_refuses_tests_it_cannot_write(tmp_path):
    """Directions other than x and pinned ties are not in the deck: a clear error
    naming the field, not a deck of another test."""
    base = CaseConfig.smoke()
    net = base.generate_network()
    for over, field in (({"test.direction": "z"}, "test.direction"),
                        ({"test.tie": "pinned"}, "test.tie")):
        cfg = apply_overrides(base, over)
        with pytest.raises(ValueError, match=field):
            write_tensile_deck(tmp_path / "t.k", net, cfg.to_materials(),
                               cfg.to_tensile_options())
