"""Tests of fibredyn.network.generate: distributions, targets, geometry, reproducibility."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
from scipy import stats as sps

from fibredyn.network.generate import (
    Fixed,
    Isotropic,
    Lognormal,
    MaterialMixture,
    Normal,
    TableOrientation,
    VonMises,
    clip_line_to_cell,
    generate_network,
    parse_diameter,
    parse_orientation,
)
from fibredyn.network.stats import count_fibre_contacts, network_stats

RHO = 1.18e-6


def _rng(seed=123):
    return np.random.Generator(np.random.PCG64(seed))


# ----------------------------------------------------------------------------- orientation
def test_isotropic_sampler_ks():
    rng = _rng()
    th = np.array([Isotropic().sample(rng) for _ in range(50_000)])
    assert th.min() >= 0.0 and th.max() < math.pi
    assert sps.kstest(th / math.pi, "uniform").pvalue > 1e-3


@pytest.mark.parametrize("mean_angle,kappa", [(0.0, 2.0), (0.7, 5.0), (2.9, 0.5)])
def test_von_mises_sampler_ks(mean_angle, kappa):
    rng = _rng(7)
    vm = VonMises(angle_deg=math.degrees(mean_angle), kappa=kappa)
    th = np.array([vm.sample(rng) for _ in range(40_000)])
    assert th.min() >= 0.0 and th.max() < math.pi
    # φ = 2θ is von Mises(2μ, κ) on the full circle; map into [2μ - π, 2μ + π)
    phi = 2.0 * th
    loc = 2.0 * vm.mean_angle
    phi = (phi - loc + math.pi) % (2.0 * math.pi) - math.pi + loc
    assert sps.kstest(phi, sps.vonmises(kappa, loc=loc).cdf).pvalue > 1e-3


def test_generated_network_angles_isotropic_ks():
    net = generate_network(n_fibres=3000, element_length=10.0, seed=11)
    assert sps.kstest(net.angle / math.pi, "uniform").pvalue > 1e-3
    # the stored angle is the chord direction of each (straight) fibre
    for f in range(0, 3000, 97):
        p = net.fibre_points(f)
        d = p[-1] - p[0]
        assert math.atan2(d[2], d[0]) % math.pi == pytest.approx(net.angle[f], abs=1e-9)


def test_generated_network_angles_von_mises_ks():
    mu, kappa = 0.3, 4.0
    net = generate_network(n_fibres=3000, element_length=10.0, orientation=("von_mises", mu, kappa),
                           seed=5)
    phi = 2.0 * net.angle
    phi = (phi - 2 * mu + math.pi) % (2 * math.pi) - math.pi + 2 * mu
    assert sps.kstest(phi, sps.vonmises(kappa, loc=2 * mu).cdf).pvalue > 1e-3


def test_table_orientation_discrete_chi_square():
    tab = TableOrientation(angles_deg=(0.0, 90.0, 45.0), weights=(2.0, 1.0, 1.0))
    rng = _rng(3)
    th = np.array([tab.sample(rng) for _ in range(20_000)])
    vals, counts = np.unique(th, return_counts=True)
    np.testing.assert_allclose(vals, [0.0, math.pi / 4, math.pi / 2])
    expected = 20_000 * np.array([0.5, 0.25, 0.25])
    assert sps.chisquare(counts, expected).pvalue > 1e-3


def test_table_orientation_histogram_bins():
    tab = parse_orientation(("table", (0.5, 1.5, 2.5), (1.0, 0.0, 1.0), "histogram"))
    rng = _rng(4)
    th = np.array([tab.sample(rng) for _ in range(20_000)])
    # bin of 1.5 is [1.0, 2.0): weight 0, never hit
    assert not ((th >= 1.0) & (th < 2.0)).any()
    # edges halfway between neighbours on the axial circle: the bin of 2.5 is
    # [2.0, (2.5 + 0.5 + π)/2) and the bin of 0.5 wraps round to [that, π) ∪ [0, 1.0)
    edge = (2.5 + 0.5 + math.pi) / 2
    lo = (th < 1.0) | (th >= edge)
    hi = (th >= 2.0) & (th < edge)
    assert (lo | hi).all()
    assert sps.chisquare([lo.sum(), hi.sum()]).pvalue > 1e-3


def test_fixed_angle_all_fibres():
    net = generate_network(n_fibres=20, orientation=("fixed", 0.0), seed=1)
    assert (net.angle == 0.0).all()
    for f in range(20):
        p = net.fibre_points(f)
        assert (p[:, 2] == p[0, 2]).all()
        assert p[0, 0] == 0.0 and p[-1, 0] == 100.0


# ----------------------------------------------------------------------------- amount
@pytest.mark.parametrize("lam", [0.3, 1.5])
def test_length_density_target(lam):
    net = generate_network(length_density=lam, seed=2)
    st = network_stats(net)
    target = lam * 1e4
    assert abs(st["fibre_length_total"] - target) <= 0.5 * net.fibre_lengths().max() + 1e-9
    assert st["length_density"] == pytest.approx(lam, rel=0.1)
    assert net.meta["target_length"] == pytest.approx(target)


def test_basis_weight_target():
    bw = 0.5  # g/m²
    net = generate_network(basis_weight=bw, diameter=("lognormal", 0.6, 0.15), seed=9)
    st = network_stats(net)
    masses = RHO * math.pi / 4 * net.diameter**2 * net.fibre_lengths()
    target = bw * 1e-6 * 1e4  # µg in the 100 µm × 100 µm cell
    assert abs(masses.sum() - target) <= 0.5 * masses.max() + 1e-15
    assert st["basis_weight"] == pytest.approx(bw, rel=0.05)
    assert net.meta["total_mass"] == pytest.approx(masses.sum(), rel=1e-12)


def test_last_fibre_rule_and_n_fibres_exact():
    net = generate_network(n_fibres=37, seed=0)
    assert net.n_fibres == 37
    # a target smaller than any fibre still keeps one fibre
    tiny = generate_network(length_density=1e-6, seed=0)
    assert tiny.n_fibres == 1


# ----------------------------------------------------------------------------- diameters
def test_lognormal_diameter_moments():
    n = 4000
    net = generate_network(n_fibres=n, diameter=("lognormal", 0.6, 0.2), element_length=20.0,
                           seed=21)
    d = net.diameter
    assert (d > 0).all()
    assert abs(d.mean() - 0.6) < 4 * 0.2 / math.sqrt(n)
    assert d.std(ddof=1) == pytest.approx(0.2, rel=0.08)
    # it really is lognormal: log(d) is normal with the implied parameters
    mu, sigma = Lognormal(mean=0.6, std=0.2).log_params
    assert sps.kstest(np.log(d), sps.norm(mu, sigma).cdf).pvalue > 1e-3


def test_normal_diameter_moments_and_truncation():
    n = 4000
    net = generate_network(n_fibres=n, diameter={"kind": "normal", "mean": 0.6, "std": 0.05},
                           element_length=20.0, seed=22)
    assert abs(net.diameter.mean() - 0.6) < 4 * 0.05 / math.sqrt(n)
    assert net.diameter.std(ddof=1) == pytest.approx(0.05, rel=0.08)
    wide = generate_network(n_fibres=500, diameter=("normal", 0.1, 0.2), element_length=20.0,
                            seed=1)
    assert (wide.diameter > 0).all()


def test_fixed_diameter_and_parse_forms():
    lognormal = Lognormal(mean=0.6, std=0.1)
    assert parse_diameter(0.6) == Fixed(value=0.6)
    assert parse_diameter(("lognormal", 0.6, 0.1)) == lognormal
    assert parse_diameter({"kind": "lognormal", "mean": 0.6, "std": 0.1}) == lognormal
    assert parse_diameter({"dist": "lognormal", "mean": 0.6, "std": 0.1}) == lognormal
    assert parse_diameter(["normal", 0.6, 0.1]) == Normal(mean=0.6, std=0.1)
    assert parse_orientation("isotropic") == Isotropic()
    vm = parse_orientation(("von_mises", 0.2, 3))
    assert vm == parse_orientation({"kind": "von_mises", "mean_angle": 0.2, "kappa": 3})
    assert vm.mean_angle == pytest.approx(0.2, abs=1e-15) and vm.kappa == 3.0
    assert vm == VonMises(angle_deg=math.degrees(0.2), kappa=3.0)
    tab = parse_orientation(("table", [0, 1], [1, 1]))
    assert tab.angles == pytest.approx((0.0, 1.0), abs=1e-15) and tab.mode == "discrete"
    assert parse_orientation({"kind": "fixed", "angle": math.pi}).angle == 0.0
    assert parse_orientation({"dist": "fixed", "angle_deg": 180.0}).angle == 0.0
    net = generate_network(n_fibres=10, seed=0)
    assert (net.diameter == 0.6).all()


# ----------------------------------------------------------------------------- geometry
def _on_boundary(p, lx, lz):
    return p[0] in (0.0, lx) or p[2] in (0.0, lz)


@pytest.mark.parametrize("cell", [(100.0, 100.0), (60.0, 140.0)])
def test_every_fibre_spans_boundary_to_boundary(cell):
    lx, lz = cell
    net = generate_network(n_fibres=400, cell=cell, seed=8, element_length=1.0)
    seg_len = np.linalg.norm(np.diff(net.points, axis=0), axis=1)
    for f in range(net.n_fibres):
        p = net.fibre_points(f)
        assert _on_boundary(p[0], lx, lz) and _on_boundary(p[-1], lx, lz)
        assert (p[:, 0] >= 0).all() and (p[:, 0] <= lx).all()
        assert (p[:, 2] >= 0).all() and (p[:, 2] <= lz).all()
        L = np.linalg.norm(p[-1] - p[0])
        assert L >= 2.0  # min_length = 2 element lengths
        n = p.shape[0] - 1
        assert n == math.ceil(L / 1.0 - 1e-9)
        s = seg_len[net.fibre_ptr[f]:net.fibre_ptr[f + 1] - 1]
        np.testing.assert_allclose(s, L / n, rtol=1e-9)
        # the chord crosses the interior: its ends are not on the same side
        same_x = p[0, 0] == p[-1, 0] and p[0, 0] in (0.0, lx)
        same_z = p[0, 2] == p[-1, 2] and p[0, 2] in (0.0, lz)
        assert not (same_x or same_z)


def test_clip_line_to_cell_cases():
    (a, b) = clip_line_to_cell(50.0, 50.0, 0.0, 100.0, 100.0)
    assert a == (0.0, 50.0) and b == (100.0, 50.0)
    (a, b) = clip_line_to_cell(50.0, 20.0, math.pi / 2, 100.0, 100.0)
    assert a[1] == 0.0 and b[1] == 100.0 and a[0] == pytest.approx(50.0)
    (a, b) = clip_line_to_cell(10.0, 10.0, math.pi / 4, 100.0, 100.0)
    assert a == pytest.approx((0.0, 0.0)) and b == pytest.approx((100.0, 100.0))


def test_waviness_keeps_ends_and_amplitude():
    A, lam = 2.0, 20.0
    net = generate_network(n_fibres=30, waviness_amplitude=A, waviness_wavelength=lam, seed=3,
                           element_length=0.5)
    straight = generate_network(n_fibres=30, seed=3, element_length=0.5)
    # same seed: same chords (waviness draws do not shift the stream)
    np.testing.assert_array_equal(net.angle, straight.angle)
    for f in range(30):
        p, q = net.fibre_points(f), straight.fibre_points(f)
        np.testing.assert_array_equal(p[0], q[0])
        np.testing.assert_array_equal(p[-1], q[-1])
        u = (q[-1] - q[0]) / np.linalg.norm(q[-1] - q[0])
        rel = p - q[0]
        dev = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)
        assert dev.max() == pytest.approx(A, rel=0.02)
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        assert seg.max() <= 0.5 + 1e-9
        assert (seg.max() - seg.min()) / seg.max() < 0.03  # equal arc steps
    assert (net.fibre_lengths() > straight.fibre_lengths()).all()


def test_vertical_planes_and_no_initial_contacts():
    net = generate_network(n_fibres=50, diameter=("lognormal", 0.6, 0.2), y0=1.0, seed=4)
    spacing = net.meta["params"]["plane_spacing"]
    assert spacing == pytest.approx(1.5 * net.diameter.max())
    for f in range(50):
        y = net.fibre_points(f)[:, 1]
        assert (y == y[0]).all()
        assert y[0] == pytest.approx(1.0 + f * spacing + net.diameter[f] / 2)
    assert count_fibre_contacts(net, 0.0).shape == (0, 2)
    st = network_stats(net)
    assert st["y_min"] == pytest.approx(1.0)


def test_material_forms():
    net = generate_network(n_fibres=5, material=[0, 1, 1, 2, 0], seed=0)
    np.testing.assert_array_equal(net.material, [0, 1, 1, 2, 0])
    mix = generate_network(n_fibres=2000, element_length=20.0, seed=0,
                           material=MaterialMixture((0, 3), (3.0, 1.0)))
    frac = (mix.material == 3).mean()
    assert frac == pytest.approx(0.25, abs=0.04)
    assert set(np.unique(mix.material)) == {0, 3}


# ----------------------------------------------------------------------------- reproducibility
def _all_bytes(net):
    return [a.tobytes() for a in (net.points, net.fibre_ptr, net.diameter, net.material,
                                  net.cell, net.angle)]


KW = dict(length_density=0.8, diameter=("lognormal", 0.6, 0.1),
          orientation=("von_mises", 0.4, 2.0), waviness_amplitude=0.5)


def test_same_seed_bit_identical():
    a = generate_network(seed=42, **KW)
    b = generate_network(seed=42, **KW)
    assert _all_bytes(a) == _all_bytes(b)
    assert json.dumps(a.meta, sort_keys=True) == json.dumps(b.meta, sort_keys=True)
    assert a.meta["seed"] == 42


def test_different_seeds_differ():
    a = generate_network(seed=1, **KW)
    b = generate_network(seed=2, **KW)
    assert a.points.shape != b.points.shape or a.points.tobytes() != b.points.tobytes()
    assert a.angle[0] != b.angle[0]


def test_golden_hash_isotropic():
    """Pins the exact arrays of a small network (PCG64.random + math.cos/sin + IEEE
    arithmetic only). A failure on another machine means generation is not
    bit-reproducible there (or NumPy changed PCG64/Generator.random)."""
    net = generate_network(n_fibres=5, seed=0, element_length=5.0)
    h = hashlib.sha256(b"".join(_all_bytes(net))).hexdigest()
    assert h == GOLDEN, h


GOLDEN = "2153f55d2d017dc84b556861d43a7150e60251886895899492940c4e5535ade1"


def test_meta_is_json_and_complete():
    net = generate_network(seed=3, **KW)
    text = json.dumps(net.meta, allow_nan=False)
    meta = json.loads(text)
    p = meta["params"]
    assert p["diameter"] == {"kind": "lognormal", "mean": 0.6, "std": 0.1}
    assert p["orientation"]["kind"] == "von_mises"
    assert p["length_density"] == 0.8 and p["n_fibres"] is None
    assert meta["generator_version"] >= 1 and meta["stage"] == "generated"


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n_fibres=10, length_density=1.0), "exactly one"),
        (dict(n_fibres=0), "n_fibres"),
        (dict(n_fibres=True), "n_fibres"),
        (dict(n_fibres=2.5), "n_fibres"),
        (dict(length_density=-1.0), "length_density"),
        (dict(basis_weight=float("nan")), "basis_weight"),
        (dict(n_fibres=5, cell=(100.0, -1.0)), r"cell\[1\]"),
        (dict(n_fibres=5, cell=(100.0,)), "cell"),
        (dict(n_fibres=5, diameter=-0.6), "diameter"),
        (dict(n_fibres=5, diameter=("lognormal", 0.6)), "diameter"),
        (dict(n_fibres=5, diameter=("weibull", 0.6, 0.1)), "diameter.kind"),
        (dict(n_fibres=5, diameter={"kind": "normal", "mean": 0.6}), "diameter"),
        (dict(n_fibres=5, diameter=("normal", 0.6, -0.1)), "diameter.std"),
        (dict(n_fibres=5, orientation="aligned"), "orientation"),
        (dict(n_fibres=5, orientation=("von_mises", 0.0, -1.0)), "orientation.kappa"),
        (dict(n_fibres=5, orientation=("table", [0.0, 1.0], [1.0])), "orientation.weights"),
        (dict(n_fibres=5, orientation=("table", [0.0], [0.0])), "orientation.weights"),
        (dict(n_fibres=5, orientation=("table", [0.0, math.pi], [1, 1])), "orientation.angles"),
        (dict(n_fibres=5, orientation=("table", [0.0], [1.0], "spline")), "orientation.mode"),
        (dict(n_fibres=5, fibre_density=0.0), "fibre_density"),
        (dict(n_fibres=5, element_length=0.0), "element_length"),
        (dict(n_fibres=5, element_length=60.0), "element_length"),
        (dict(n_fibres=5, min_length=150.0), "min_length"),
        (dict(n_fibres=5, waviness_amplitude=-1.0), "waviness_amplitude"),
        (dict(n_fibres=5, waviness_amplitude=1.0, waviness_wavelength=2.0), "waviness_wavelength"),
        (dict(n_fibres=5, plane_spacing=0.3), "plane_spacing"),
        (dict(n_fibres=5, y0=float("inf")), "y0"),
        (dict(n_fibres=5, seed=-1), "seed"),
        (dict(n_fibres=5, seed=1.5), "seed"),
        (dict(n_fibres=5, material=[0, 1]), "material"),
        (dict(n_fibres=5, material=-1), "material"),
        (dict(length_density=1.0, material=[0, 1]), "material"),
        (dict(n_fibres=5, material={"kind": "mixture", "ids": [0], "weights": [1, 2]}),
         "material.weights"),
    ],
)
def test_validation_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        generate_network(**kwargs)


def test_validation_message_names_value_and_allowed():
    with pytest.raises(ValueError) as exc:
        generate_network(n_fibres=5, diameter=-0.6)
    msg = str(exc.value)
    assert "network.diameter = -0.6" in msg and "must be > 0" in msg


def test_orientation_only_realizations_share_positions_and_diameters():
    """Common random numbers: with position_seed and diameter_seed fixed, changing seed
    changes the orientations only (every fibre passes through the same random point and
    keeps its diameter); with no sub-seed the historical single stream is unchanged."""
    import numpy as np

    from fibredyn.network.generate import generate_network

    kw = dict(n_fibres=12, element_length=2.0,
              diameter={"kind": "lognormal", "mean": 0.6, "std": 0.1})
    a = generate_network(seed=1, position_seed=0, diameter_seed=0, **kw)
    b = generate_network(seed=2, position_seed=0, diameter_seed=0, **kw)
    assert not np.allclose(a.angle, b.angle)
    np.testing.assert_array_equal(a.diameter, b.diameter)
    c = generate_network(seed=1, position_seed=0, orientation_seed=5, diameter_seed=0, **kw)

    def line(net, f):  # a point and the unit direction of fibre f in the x–z plane
        p = net.fibre_points(f)[:, [0, 2]]
        d = p[-1] - p[0]
        return p[0], d / np.linalg.norm(d)

    # the same random point lies on fibre f of all three networks: the crossing of a's
    # and b's lines lies on c's line
    for f in range(a.n_fibres):
        (p1, d1), (p2, d2), (p3, d3) = line(a, f), line(b, f), line(c, f)
        t = np.linalg.solve(np.column_stack([d1, -d2]), p2 - p1)
        x = p1 + t[0] * d1
        r = x - p3
        assert abs(d3[0] * r[1] - d3[1] * r[0]) < 1e-8
    np.testing.assert_array_equal(c.diameter, a.diameter)
    assert not np.allclose(c.angle, a.angle)
    # orientation stream fixed, positions varied: same angles
    d = generate_network(seed=1, position_seed=7, orientation_seed=3, diameter_seed=0, **kw)
    e = generate_network(seed=9, position_seed=8, orientation_seed=3, diameter_seed=0, **kw)
    np.testing.assert_array_equal(d.angle, e.angle)
    # no sub-seed: one stream (bit-identical to generation without the new arguments)
    f1 = generate_network(seed=3, **kw)
    f2 = generate_network(seed=3, position_seed=None, orientation_seed=None, **kw)
    np.testing.assert_array_equal(f1.points, f2.points)
    with pytest.raises(ValueError, match="orientation_seed"):
        generate_network(seed=3, orientation_seed=-1, **kw)
