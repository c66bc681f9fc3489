"""Tests of fibredyn.network.stats: orientation, Herman's parameter, coverage, contacts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fibredyn.network.generate import generate_network
from fibredyn.network.stats import (
    count_fibre_contacts,
    hermans_parameter,
    network_stats,
    orientation_tensor,
    raster_coverage,
    segment_distances,
)
from fibredyn.network.types import Network


def make_network(polylines, diameter=0.6, cell=(100.0, 100.0), material=0):
    """Network from a list of (n_i, 3) point arrays."""
    pts = np.concatenate([np.asarray(p, dtype=float) for p in polylines])
    ptr = np.concatenate([[0], np.cumsum([len(p) for p in polylines])]).astype(np.int64)
    F = len(polylines)
    d = np.broadcast_to(np.asarray(diameter, dtype=float), (F,)).copy()
    ang = np.zeros(F)
    for f, p in enumerate(polylines):
        p = np.asarray(p, dtype=float)
        ang[f] = math.atan2(p[-1, 2] - p[0, 2], p[-1, 0] - p[0, 0]) % math.pi
    return Network(pts, ptr, d, np.full(F, material, dtype=np.int64),
                   np.asarray(cell, dtype=float), ang, {})


def line(a, b, n=10):
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return a + t * (b - a)


# ----------------------------------------------------------------------------- orientation
def test_hermans_all_along_x_and_z():
    along_x = make_network([line((0, 0.3, z), (100, 0.3, z)) for z in (10, 40, 70)])
    along_z = make_network([line((x, 0.3, 0), (x, 0.3, 100)) for x in (10, 40, 70)])
    assert hermans_parameter(along_x, "x") == pytest.approx(1.0)
    assert hermans_parameter(along_x, "z") == pytest.approx(-1.0)
    assert hermans_parameter(along_z, "x") == pytest.approx(-1.0)
    assert hermans_parameter(along_z, "z") == pytest.approx(1.0)
    np.testing.assert_allclose(orientation_tensor(along_x), [[1, 0], [0, 0]], atol=1e-15)


def test_hermans_isotropic_near_zero_and_trace_one():
    net = generate_network(n_fibres=3000, element_length=5.0, seed=17)
    A = orientation_tensor(net)
    assert np.trace(A) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(A, A.T)
    assert abs(hermans_parameter(net, "x")) < 0.06
    assert abs(hermans_parameter(net, math.pi / 4)) < 0.06


def test_hermans_von_mises_matches_bessel_ratio():
    from scipy.special import i0, i1

    kappa = 3.0
    net = generate_network(n_fibres=3000, element_length=5.0, seed=18,
                           orientation=("von_mises", 0.0, kappa))
    # ⟨cos 2θ⟩ = I1(κ)/I0(κ) per fibre; length weighting changes this only slightly
    assert hermans_parameter(net, "x") == pytest.approx(i1(kappa) / i0(kappa), abs=0.06)


def test_orientation_tensor_diagonal_and_points_api():
    d = line((0, 0, 0), (50, 0, 50), n=7)
    A = orientation_tensor(d, np.array([0, 8]))
    np.testing.assert_allclose(A, [[0.5, 0.5], [0.5, 0.5]], atol=1e-14)
    assert hermans_parameter(d, math.pi / 4, fibre_ptr=np.array([0, 8])) == pytest.approx(1.0)
    # length weighting: a long x segment and a short z segment
    two = make_network([line((0, 0, 0), (30, 0, 0), 3), line((0, 0, 5), (0, 0, 15), 1)])
    np.testing.assert_allclose(orientation_tensor(two), [[0.75, 0], [0, 0.25]], atol=1e-14)
    # vertical segments carry no in-plane weight
    vert = make_network([line((5, 0, 5), (5, 10, 5), 2), line((0, 0, 1), (10, 0, 1), 2)])
    np.testing.assert_allclose(orientation_tensor(vert), [[1, 0], [0, 0]], atol=1e-14)
    with pytest.raises(ValueError, match="axis"):
        hermans_parameter(two, "y")
    with pytest.raises(ValueError, match="points"):
        orientation_tensor(np.zeros((4, 2)))


# ----------------------------------------------------------------------------- coverage
def test_coverage_single_fibre_and_overlap():
    one = make_network([line((0, 0.3, 50), (100, 0.3, 50))])
    frac, res = raster_coverage(one)
    assert res == pytest.approx(0.15)
    assert frac == pytest.approx(0.6 * 100 / 1e4, rel=0.05)
    cross = make_network([line((0, 0.3, 50), (100, 0.3, 50)), line((50, 1.0, 0), (50, 1.0, 100))])
    st = network_stats(cross)
    assert st["coverage_projected"] == pytest.approx(2 * 0.6 * 100 / 1e4)
    # the overlap square (0.6 × 0.6 µm²) is counted once
    expected = (2 * 60.0 - 0.36) / 1e4
    assert st["coverage_raster"] == pytest.approx(expected, rel=0.05)
    assert st["coverage_raster"] < st["coverage_projected"]


def test_raster_coverage_matches_poisson_line_estimate():
    net = generate_network(n_fibres=100, seed=1)
    st = network_stats(net)
    # random lines: covered ≈ 1 - exp(-projected coverage)
    assert st["coverage_raster"] == pytest.approx(1 - math.exp(-st["coverage_projected"]), abs=0.03)


# ----------------------------------------------------------------------------- contacts
def crossing_grid(n_x=3, n_z=4, d=0.6, gap=0.0):
    """n_x fibres along x at the bottom, n_z along z resting on them (centre distance d+gap)."""
    r = d / 2
    fx = [line((0, r, z), (100, r, z), 100) for z in np.linspace(20, 80, n_x)]
    fz = [line((x, r + d + gap, 0), (x, r + d + gap, 100), 100) for x in np.linspace(15, 85, n_z)]
    return make_network(fx + fz, diameter=d)


def test_contacts_on_crossing_grid():
    net = crossing_grid(gap=-0.01)  # slight interpenetration -> touching
    pairs, locs = count_fibre_contacts(net, gap_tol=0.0, return_locations=True)
    assert pairs.shape == (12, 2)
    expected = {(i, 3 + j) for i in range(3) for j in range(4)}
    assert {tuple(p) for p in pairs.tolist()} == expected
    # each contact located at the crossing point
    for (a, b), loc in zip(pairs, locs, strict=True):
        z = net.fibre_points(a)[0, 2]
        x = net.fibre_points(b)[0, 0]
        assert loc[0] == pytest.approx(x, abs=1e-9) and loc[2] == pytest.approx(z, abs=1e-9)
    st = network_stats(net, contact_pairs=pairs)
    assert st["n_contacts"] == 12 and st["n_contact_pairs"] == 12
    assert st["contacts_per_fibre_mean"] == pytest.approx(24 / 7)
    assert st["n_fibres_without_contact"] == 0


def test_contacts_gap_tolerance():
    net = crossing_grid(gap=0.05)
    assert count_fibre_contacts(net, gap_tol=0.0).shape == (0, 2)
    assert count_fibre_contacts(net, gap_tol=0.06).shape == (12, 2)


def test_contact_counting_parallel_and_double_crossing():
    # two parallel touching fibres -> one contact (one stretch), not one per segment
    par = make_network([line((0, 0.3, 50), (100, 0.3, 50), 100),
                        line((0, 0.3, 50.59), (100, 0.3, 50.59), 100)])
    assert count_fibre_contacts(par, 0.0).shape == (1, 2)
    # a wavy fibre crossing a straight one twice -> two contacts
    s = np.linspace(0, 100, 201)
    wavy = np.stack([s, np.full_like(s, 0.9), 50 + 10 * np.sin(2 * np.pi * s / 100)], axis=1)
    straight = line((0, 0.3, 50), (100, 0.3, 50), 100)
    net = make_network([straight, wavy])
    pairs = count_fibre_contacts(net, 0.05)
    # crossings at s = 0, 50, 100: all three are distinct contacts
    assert pairs.shape == (3, 2) and (pairs == [0, 1]).all()


def test_contacts_flat_random_network_theory():
    net = generate_network(n_fibres=100, seed=1)
    flat = net.with_points(net.points * np.array([1.0, 0.0, 1.0]) + np.array([0.0, 0.3, 0.0]))
    pairs = count_fibre_contacts(flat, 0.0)
    L = flat.fibre_lengths()
    # random chords in a convex cell: P(i, j cross) ≈ 2 L_i L_j / (π A)
    expected = sum(2 * L[i] * L[j] / (math.pi * 1e4) for i in range(100) for j in range(i + 1, 100))
    assert len(pairs) == pytest.approx(expected, rel=0.15)
    assert (pairs[:, 0] < pairs[:, 1]).all()


def test_segment_distances_against_sampling():
    rng = np.random.default_rng(0)
    K = 300
    p1, q1, p2, q2 = (rng.normal(size=(K, 3)) for _ in range(4))
    q2[:10] = p2[:10]  # degenerate second segments
    q1[10:20] = p1[10:20]  # degenerate first segments
    q2[20:30] = p2[20:30] + (q1[20:30] - p1[20:30])  # parallel
    dist, s, t = segment_distances(p1, q1, p2, q2)
    u = np.linspace(0, 1, 401)
    for k in range(K):
        a = p1[k] + u[:, None] * (q1[k] - p1[k])
        b = p2[k] + u[:, None] * (q2[k] - p2[k])
        brute = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)).min()
        assert dist[k] <= brute + 1e-12
        assert dist[k] == pytest.approx(brute, abs=2e-2)
        c1 = p1[k] + s[k] * (q1[k] - p1[k])
        c2 = p2[k] + t[k] * (q2[k] - p2[k])
        assert np.linalg.norm(c1 - c2) == pytest.approx(dist[k], abs=1e-12)
    assert ((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)).all()


# ----------------------------------------------------------------------------- summary
def test_network_stats_json_and_values():
    net = generate_network(n_fibres=40, seed=2, diameter=("lognormal", 0.6, 0.1))
    st = network_stats(net)
    text = json.dumps(st, allow_nan=False)
    assert json.loads(text) == st
    for k in ("n_fibres", "fibre_length_mean", "fibre_length_std", "fibre_length_total",
              "length_density", "basis_weight", "diameter_mean", "diameter_std",
              "orientation_tensor", "hermans_x", "coverage_projected", "coverage_raster",
              "thickness"):
        assert k in st
    assert st["n_fibres"] == 40
    assert st["fibre_length_total"] == pytest.approx(net.fibre_lengths().sum())
    assert st["diameter_mean"] == pytest.approx(net.diameter.mean())
    assert st["hermans_x"] == pytest.approx(hermans_parameter(net, "x"))
    top = net.points[:, 1].max() + net.diameter[-1] / 2
    assert st["thickness"] == pytest.approx(top - 0.0)
    mass = 1.18e-6 * math.pi / 4 * (net.diameter**2 * net.fibre_lengths()).sum()
    assert st["basis_weight"] == pytest.approx(mass / 1e4 * 1e6)


def test_network_stats_contact_pairs_validation():
    net = crossing_grid()
    with pytest.raises(ValueError, match="contact_pairs"):
        network_stats(net, contact_pairs=[[0, 0]])
    with pytest.raises(ValueError, match="contact_pairs"):
        network_stats(net, contact_pairs=[[0, 99]])
    with pytest.raises(ValueError, match="contact_pairs"):
        network_stats(net, contact_pairs=[[0.5, 1.0]])
    st = network_stats(net, contact_pairs=np.zeros((0, 2), dtype=int))
    assert st["n_contacts"] == 0 and st["n_fibres_without_contact"] == 7
