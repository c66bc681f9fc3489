"""Tests of the contact search: segment closest points, narrow phase, broad phase."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from fibredyn.contact.broadphase import (
    NeighbourList,
    _sym3_min_eigenvalue,
    affine_fit,
    brute_force_pairs,
    default_cell_size,
    find_pairs,
    merge_new_pairs,
)
from fibredyn.contact.narrowphase import narrowphase, segment_closest_points

A = np.array


def scp(p0, p1, q0, q1):
    return segment_closest_points(
        A(p0, dtype=float), A(p1, dtype=float), A(q0, dtype=float), A(q1, dtype=float)
    )


# --------------------------------------------------------------------------- hand-derived


@pytest.mark.parametrize(
    "p0, p1, q0, q1, s, t, d2",
    [
        # perpendicular crossing, offset 1 in z
        ((-1, 0, 0), (1, 0, 0), (0, -1, 1), (0, 1, 1), 0.5, 0.5, 1.0),
        # parallel offset by 1, overlap x in [1, 2]: midpoint x = 1.5
        ((0, 0, 0), (2, 0, 0), (1, 1, 0), (3, 1, 0), 0.75, 0.25, 1.0),
        # parallel, reversed direction
        ((0, 0, 0), (2, 0, 0), (3, 1, 0), (1, 1, 0), 0.75, 0.75, 1.0),
        # parallel, no overlap: nearest ends
        ((0, 0, 0), (1, 0, 0), (2, 1, 0), (3, 1, 0), 1.0, 0.0, 2.0),
        ((2, 1, 0), (3, 1, 0), (0, 0, 0), (1, 0, 0), 0.0, 1.0, 2.0),
        # collinear end-to-end touching
        ((0, 0, 0), (1, 0, 0), (1, 0, 0), (2, 0, 0), 1.0, 0.0, 0.0),
        # collinear separated
        ((0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), 1.0, 0.0, 1.0),
        # overlapping collinear: overlap x in [1, 2]
        ((0, 0, 0), (2, 0, 0), (1, 0, 0), (3, 0, 0), 0.75, 0.25, 0.0),
        # one contains the other
        ((0, 0, 0), (4, 0, 0), (1, 0, 0), (2, 0, 0), 0.375, 0.5, 0.0),
        # identical segments
        ((0, 0, 0), (1, 1, 1), (0, 0, 0), (1, 1, 1), 0.5, 0.5, 0.0),
        # degenerate point vs segment, projection inside and beyond the end
        ((0.5, 1, 0), (0.5, 1, 0), (0, 0, 0), (1, 0, 0), 0.0, 0.5, 1.0),
        ((3, 1, 0), (3, 1, 0), (0, 0, 0), (1, 0, 0), 0.0, 1.0, 5.0),
        ((0, 0, 0), (1, 0, 0), (-1, 2, 0), (-1, 2, 0), 0.0, 0.0, 5.0),
        # both degenerate
        ((1, 2, 3), (1, 2, 3), (1, 2, 5), (1, 2, 5), 0.0, 0.0, 4.0),
        # skew, interior closest points
        ((0, 0, 0), (2, 0, 0), (0, -1, 1), (2, 1, 1), 0.5, 0.5, 1.0),
        # skew, clamped at an end of P
        ((0, 0, 0), (1, 0, 0), (3, -1, 1), (3, 1, 1), 1.0, 0.5, 5.0),
        # end of P to interior of Q (T shape in a plane)
        ((0, 0, 0), (1, 0, 0), (2, -1, 0), (2, 1, 0), 1.0, 0.5, 1.0),
        # both clamped (end to end, skew)
        ((0, 0, 0), (1, 0, 0), (2, 1, 0), (2, 2, 0), 1.0, 0.0, 2.0),
    ],
)
def test_closest_points_hand_derived(p0, p1, q0, q1, s, t, d2):
    s_, t_, d2_ = scp(p0, p1, q0, q1)
    assert s_ == pytest.approx(s, abs=1e-12)
    assert t_ == pytest.approx(t, abs=1e-12)
    assert d2_ == pytest.approx(d2, abs=1e-12)


def test_nearly_parallel_is_midpoint():
    # tilt far below the parallel tolerance: treated as parallel (midpoint of overlap)
    s, t, d2 = scp((0, 0, 0), (2, 0, 0), (1, 1, 0), (3, 1 + 1e-9, 0))
    assert s == pytest.approx(0.75, abs=1e-8)
    assert t == pytest.approx(0.25, abs=1e-8)
    assert d2 == pytest.approx(1.0, abs=1e-8)


def test_tiny_segment_no_nan():
    s, t, d2 = scp((0, 0, 0), (1e-200, 0, 0), (0, 1, 0), (1, 1, 0))
    assert np.isfinite([s, t, d2]).all()
    assert d2 == pytest.approx(1.0)
    s, t, d2 = scp((0, 0, 0), (1e-14, 1e-14, 0), (0.5, -1, 1), (0.5, 1, 1))
    assert np.isfinite([s, t, d2]).all()
    assert d2 == pytest.approx(1.25)


def test_sliding_parallel_is_continuous():
    """One segment slides along a parallel one: s, t follow the overlap midpoint."""
    for tilt in (0.0, 1e-9):
        sig = np.linspace(-0.95, 0.95, 381)
        ss = np.empty_like(sig)
        tt = np.empty_like(sig)
        for k, g in enumerate(sig):
            ss[k], tt[k], d2 = scp((0, 0, 0), (1, 0, 0), (g, 0.5, 0), (g + 1, 0.5 + tilt, 0))
            assert d2 == pytest.approx(0.25, abs=1e-8)
        expect_s = 0.5 * (np.maximum(sig, 0) + np.minimum(sig + 1, 1))
        np.testing.assert_allclose(ss, expect_s, atol=1e-8)
        np.testing.assert_allclose(tt, expect_s - sig, atol=1e-8)
        step = sig[1] - sig[0]
        assert np.abs(np.diff(ss)).max() <= 0.5 * step + 1e-8
        assert np.abs(np.diff(tt)).max() <= 0.5 * step + 1e-8


# --------------------------------------------------------------------------- properties

coord = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord, coord).map(lambda v: np.array(v, dtype=float))


@st.composite
def segment_pairs(draw):
    p0, p1, q0, q1 = draw(point), draw(point), draw(point), draw(point)
    kind = draw(
        st.sampled_from(
            [
                "general",
                "parallel",
                "collinear",
                "p_point",
                "q_point",
                "both_points",
                "shared_end",
                "near_parallel",
            ]
        )
    )
    d = p1 - p0
    if kind == "parallel":
        q1 = q0 + draw(st.floats(-3, 3)) * d
    elif kind == "collinear":
        q0 = p0 + draw(st.floats(-2, 2)) * d
        q1 = p0 + draw(st.floats(-2, 2)) * d
    elif kind == "p_point":
        p1 = p0.copy()
    elif kind == "q_point":
        q1 = q0.copy()
    elif kind == "both_points":
        p1 = p0.copy()
        q1 = q0.copy()
    elif kind == "shared_end":
        q0 = p1.copy()
    elif kind == "near_parallel":
        eps = draw(st.floats(1e-12, 1e-4))
        q1 = q0 + d + eps * draw(point)
    return p0, p1, q0, q1


def _sampled_min_d2(p0, p1, q0, q1, rng, n=400):
    u = np.concatenate([[0.0, 1.0, 0.0, 1.0], rng.random(n)])
    v = np.concatenate([[0.0, 0.0, 1.0, 1.0], rng.random(n)])
    P = p0 + u[:, None] * (p1 - p0)
    Q = q0 + v[:, None] * (q1 - q0)
    d2 = ((P[:, None, :] - Q[None, :, :]) ** 2).sum(-1)
    return d2.min()


@settings(max_examples=400, deadline=None)
@given(segment_pairs(), st.integers(0, 2**31 - 1))
def test_closest_points_properties(seg, seed):
    p0, p1, q0, q1 = seg
    s, t, d2 = segment_closest_points(p0, p1, q0, q1)
    assert np.isfinite([s, t, d2]).all()
    assert 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0
    assert d2 >= 0.0
    scale2 = ((p1 - p0) ** 2).sum() + ((q1 - q0) ** 2).sum() + ((p0 - q0) ** 2).sum()
    tol = 1e-9 * scale2 + 1e-300
    d1, d2v = p1 - p0, q1 - q0
    a, e = d1 @ d1, d2v @ d2v
    if (np.cross(d1, d2v) ** 2).sum() <= 1e-12 * a * e:
        # (nearly) parallel branch returns the overlap midpoint: within the tilt allowed
        # (sin <= 1e-6) the distance may exceed the minimum by <= 1e-6 * max length
        lmax = np.sqrt(max(a, e))
        tol += 2.2e-6 * lmax * np.sqrt(d2) + 1.1e-12 * lmax**2
    # d2 is the distance of the returned points
    diff = (p0 + s * (p1 - p0)) - (q0 + t * (q1 - q0))
    assert abs((diff**2).sum() - d2) <= tol
    # no sampled point pair is closer
    assert d2 <= _sampled_min_d2(p0, p1, q0, q1, np.random.default_rng(seed)) + tol
    # symmetric in the order of the segments
    s2, t2, d2b = segment_closest_points(q0, q1, p0, p1)
    assert abs(d2b - d2) <= tol


# --------------------------------------------------------------------------- narrow phase


def test_narrowphase_gap_and_normal():
    x = A([[0, 0, 0], [2, 0, 0], [1, -1, 1], [1, 1, 1], [1, -1, 0], [1, 1, 0]], dtype=float)
    conn = A([[0, 1], [2, 3], [4, 5]], dtype=np.int64)
    radius = A([0.3, 0.2, 0.1])
    pairs = A([[0, 1], [1, 0], [0, 2]], dtype=np.int64)
    out_s = np.full(3, np.nan)
    out_t = np.full(3, np.nan)
    out_gap = np.full(3, np.nan)
    out_n = np.full((3, 3), np.nan)
    n = narrowphase(x, conn, radius, pairs, 3, out_s, out_t, out_gap, out_n)
    assert n == 3
    np.testing.assert_allclose(out_s, [0.5, 0.5, 0.5])
    np.testing.assert_allclose(out_t, [0.5, 0.5, 0.5])
    np.testing.assert_allclose(out_gap, [0.5, 0.5, -0.4])
    np.testing.assert_allclose(out_n[0], [0, 0, -1])  # from j (above) to i
    np.testing.assert_allclose(out_n[1], [0, 0, 1])
    # intersecting segments: unit vector perpendicular to element i
    assert np.linalg.norm(out_n[2]) == pytest.approx(1.0)
    assert abs(out_n[2] @ A([1.0, 0, 0])) < 1e-12


def test_narrowphase_only_n_pairs():
    x = A([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    conn = A([[0, 1], [2, 3]], dtype=np.int64)
    pairs = A([[0, 1], [0, 1]], dtype=np.int64)
    out = [np.full(2, -7.0), np.full(2, -7.0), np.full(2, -7.0), np.full((2, 3), -7.0)]
    assert narrowphase(x, conn, A([0.1, 0.1]), pairs, 1, *out) == 1
    assert out[2][0] == pytest.approx(0.8) and out[2][1] == -7.0
    np.testing.assert_allclose(out[3][0], [0, -1, 0])


# --------------------------------------------------------------------------- networks


def fibre_network(n_fibres, n_seg, box, height, radius=0.3, seg_len=1.0, seed=0):
    """Random straight fibres (x–z plane, y up) of ``n_seg`` elements each.

    Returns ``x, conn, radius, active, fibre, arc0, arc1``.
    """
    rng = np.random.default_rng(seed)
    L = n_seg * seg_len
    xs, conns = [], []
    for f in range(n_fibres):
        c = A([rng.uniform(0, box), rng.uniform(0, height), rng.uniform(0, box)])
        th = rng.uniform(0, np.pi)
        d = A([np.cos(th), rng.uniform(-0.05, 0.05), np.sin(th)])
        d /= np.linalg.norm(d)
        s = np.linspace(-L / 2, L / 2, n_seg + 1)
        xs.append(c + s[:, None] * d)
        base = f * (n_seg + 1)
        conns.append(np.stack([base + np.arange(n_seg), base + np.arange(1, n_seg + 1)], 1))
    x = np.concatenate(xs)
    conn = np.concatenate(conns).astype(np.int64)
    E = conn.shape[0]
    fib = np.repeat(np.arange(n_fibres), n_seg).astype(np.int64)
    k = np.tile(np.arange(n_seg), n_fibres)
    return (
        x,
        conn,
        np.full(E, radius),
        np.ones(E, bool),
        fib,
        k * seg_len * 1.0,
        (k + 1) * seg_len * 1.0,
    )


def segment_soup(n, box, seed=0):
    """Independent random segments (own nodes), varied lengths (some zero) and radii."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, box, (n, 3))
    length = rng.uniform(0, 3, n)
    length[rng.random(n) < 0.05] = 0.0
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    x = np.concatenate([a, a + length[:, None] * d])
    conn = np.stack([np.arange(n), np.arange(n, 2 * n)], 1).astype(np.int64)
    return (
        x,
        conn,
        rng.uniform(0.05, 0.5, n),
        np.ones(n, bool),
        np.full(n, -1, np.int64),
        np.zeros(n),
        length.copy(),
    )


@njit
def _all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, excl, cutoff):
    """All non-excluded active pairs with capsule gap <= cutoff, by exact distances."""
    E = conn.shape[0]
    out = []
    for i in range(E):
        if not active[i]:
            continue
        for j in range(i + 1, E):
            if not active[j]:
                continue
            a0, a1, b0, b1 = conn[i, 0], conn[i, 1], conn[j, 0], conn[j, 1]
            if a0 == b0 or a0 == b1 or a1 == b0 or a1 == b1:
                continue
            if fibre[i] >= 0 and fibre[i] == fibre[j]:
                g = max(0.0, max(arc0[i], arc0[j]) - min(arc1[i], arc1[j]))
                if g < excl * (radius[i] + radius[j]):
                    continue
            s, t, d2 = segment_closest_points(x[a0], x[a1], x[b0], x[b1])
            if np.sqrt(d2) - radius[i] - radius[j] <= cutoff:
                out.append((i, j))
    return out


def _gaps(x, conn, radius, pairs):
    n = len(pairs)
    g = np.empty(n)
    narrowphase(
        x,
        conn,
        radius,
        np.ascontiguousarray(pairs, dtype=np.int64),
        n,
        np.empty(n),
        np.empty(n),
        g,
        np.empty((n, 3)),
    )
    return g


def _run_find(net, extra, excl=1.5, cell=None, cap=None):
    x, conn, radius, active, fibre, arc0, arc1 = net
    if cell is None:
        cell = default_cell_size(x, conn, radius, active, extra)
    buf = np.empty((cap or 1, 2), np.int64)
    n = find_pairs(x, conn, radius, active, fibre, arc0, arc1, extra, excl, cell, buf)
    if n > buf.shape[0]:
        buf = np.empty((n, 2), np.int64)
        assert find_pairs(x, conn, radius, active, fibre, arc0, arc1, extra, excl, cell, buf) == n
    return buf[:n]


def _run_brute(net, extra, excl=1.5):
    x, conn, radius, active, fibre, arc0, arc1 = net
    buf = np.empty((1, 2), np.int64)
    n = brute_force_pairs(x, conn, radius, active, fibre, arc0, arc1, extra, excl, buf)
    buf = np.empty((n, 2), np.int64)
    brute_force_pairs(x, conn, radius, active, fibre, arc0, arc1, extra, excl, buf)
    return buf[:n]


def _as_set(pairs):
    return {(int(i), int(j)) for i, j in pairs}


@pytest.mark.parametrize(
    "net",
    [
        fibre_network(40, 50, box=30.0, height=5.0, seed=1),  # 2000 fibre elements
        segment_soup(2000, box=25.0, seed=2),
    ],
    ids=["fibres", "soup"],
)
@pytest.mark.parametrize("skin", [0.1, 0.5])
def test_broadphase_matches_brute_force(net, skin):
    x, conn, radius, active, fibre, arc0, arc1 = net
    pairs = _run_find(net, skin)
    assert len(pairs) > 100
    assert (pairs[:, 0] < pairs[:, 1]).all()
    found = _as_set(pairs)
    assert len(found) == len(pairs)  # each pair once
    assert found == _as_set(_run_brute(net, skin))
    # superset of all pairs within the cutoff; identical after filtering by distance
    true = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 1.5, skin))
    assert true <= found
    g = _gaps(x, conn, radius, pairs)
    assert _as_set(pairs[g <= skin]) == true


@pytest.mark.parametrize("cell", [1e-3, 0.3, 50.0])
def test_broadphase_any_cell_size(cell):
    net = segment_soup(600, box=15.0, seed=3)
    assert _as_set(_run_find(net, 0.2, cell=cell)) == _as_set(_run_brute(net, 0.2))


def test_broadphase_far_clusters_cell_cap():
    a = segment_soup(300, box=5.0, seed=4)
    b = segment_soup(300, box=5.0, seed=5)
    x = np.concatenate([a[0], b[0] + 1e4])
    conn = np.concatenate([a[1], b[1] + a[0].shape[0]])
    net = (x, conn, *[np.concatenate([u, v]) for u, v in zip(a[2:], b[2:], strict=True)])
    assert _as_set(_run_find(net, 0.2)) == _as_set(_run_brute(net, 0.2))


def test_broadphase_exclusions():
    # fibre 0: a U-turn, its arms 0.5 apart; fibre 1 crosses arm 1 of fibre 0
    seg = 0.5
    arm = np.arange(0, 10.01, seg)
    p_arm1 = np.stack([arm, np.zeros_like(arm), np.zeros_like(arm)], 1)
    p_arm2 = np.stack([arm[::-1], np.zeros_like(arm), np.full_like(arm, 0.5)], 1)
    pts = np.concatenate([p_arm1, p_arm2])  # the turn at x = 10 is the jump in z
    n0 = len(pts)
    cross = A([[3.0, 0.2, -2.0], [3.0, 0.2, 0.0], [3.0, 0.2, 2.0]])
    x = np.concatenate([pts, cross])
    conn = np.concatenate(
        [np.stack([np.arange(n0 - 1), np.arange(1, n0)], 1), [[n0, n0 + 1], [n0 + 1, n0 + 2]]]
    ).astype(np.int64)
    E = conn.shape[0]
    fibre = np.zeros(E, np.int64)
    fibre[-2:] = 1
    lens = np.linalg.norm(x[conn[:, 1]] - x[conn[:, 0]], axis=1)
    arc1 = np.zeros(E)
    arc1[: n0 - 1] = np.cumsum(lens[: n0 - 1])
    arc1[n0 - 1 :] = np.cumsum(lens[n0 - 1 :])
    arc0 = arc1 - lens
    radius = np.full(E, 0.2)
    active = np.ones(E, bool)
    net = (x, conn, radius, active, fibre, arc0, arc1)
    pairs = _as_set(_run_find(net, 0.3, excl=1.5))
    assert pairs == _as_set(_run_brute(net, 0.3, excl=1.5))
    for i, j in pairs:
        assert not set(conn[i]) & set(conn[j]), "pair shares a node"
        if fibre[i] == fibre[j]:
            gap = max(0.0, max(arc0[i], arc0[j]) - min(arc1[i], arc1[j]))
            assert gap >= 1.5 * (radius[i] + radius[j])
    # arms of the U are listed (far apart along the fibre, close in space)
    assert (0, n0 - 2) in pairs
    # the segment at the turn and its neighbours along the fibre are not
    k_turn = len(arm) - 1
    assert not any((min(k_turn, m), max(k_turn, m)) in pairs for m in (k_turn - 1, k_turn + 1))
    # the crossing fibre touches arm 1 at x = 3 (elements 5 and 6 share node 6)
    assert (5, E - 2) in pairs or (6, E - 2) in pairs
    # eroding those elements removes every pair containing them
    active2 = active.copy()
    active2[[5, 6]] = False
    pairs2 = _as_set(_run_find((x, conn, radius, active2, fibre, arc0, arc1), 0.3))
    assert not any(5 in p or 6 in p for p in pairs2)
    assert pairs2 == {p for p in pairs if 5 not in p and 6 not in p}
    # exclusion_factor 0 keeps only the shared-node exclusion
    pairs0 = _as_set(_run_find(net, 0.3, excl=0.0))
    assert pairs0 >= pairs and (k_turn - 2, k_turn) in pairs0


def test_overflow_returns_true_count():
    net = fibre_network(40, 50, box=30.0, height=5.0, seed=1)
    x, conn, radius, active, fibre, arc0, arc1 = net
    full = _run_find(net, 0.3)
    small = np.full((7, 2), -1, np.int64)
    cell = default_cell_size(x, conn, radius, active, 0.3)
    n = find_pairs(x, conn, radius, active, fibre, arc0, arc1, 0.3, 1.5, cell, small)
    assert n == len(full) > 7
    np.testing.assert_array_equal(small, full[:7])
    small = np.full((7, 2), -1, np.int64)
    assert brute_force_pairs(x, conn, radius, active, fibre, arc0, arc1, 0.3, 1.5, small) == n


def test_degenerate_inputs():
    net = segment_soup(5, box=1.0)
    x, conn, radius, active, fibre, arc0, arc1 = net
    buf = np.empty((10, 2), np.int64)
    none = np.zeros(5, bool)
    assert find_pairs(x, conn, radius, none, fibre, arc0, arc1, 0.1, 1.5, 1.0, buf) == 0
    one = none.copy()
    one[0] = True
    assert find_pairs(x, conn, radius, one, fibre, arc0, arc1, 0.1, 1.5, 1.0, buf) == 0
    # all elements coincident in one point
    xz = np.zeros_like(x)
    assert find_pairs(xz, conn, radius, active, fibre, arc0, arc1, 0.0, 1.5, 1.0, buf) == 10
    xn = x.copy()
    xn[0, 0] = np.nan
    with pytest.raises(ValueError):
        find_pairs(xn, conn, radius, active, fibre, arc0, arc1, 0.1, 1.5, 1.0, buf)


# --------------------------------------------------------------------------- Verlet list


def test_neighbour_list_growth_and_rebuilds():
    net = fibre_network(40, 50, box=30.0, height=5.0, seed=7)
    x, conn, radius, active, fibre, arc0, arc1 = net
    skin = 0.4
    # plain displacements (a random field has no bulk motion to fit)
    nl = NeighbourList(skin=skin, initial_capacity=1, affine=False)
    pairs, rebuilt = nl.update(*net)
    assert rebuilt and nl.n_builds == 1 and nl.n_grows > 0
    # the list is the box-overlap candidates pruned to true capsule gap <= skin
    # (gaps exactly at the skin are decided by round-off either way)
    brute = _as_set(_run_brute(net, skin))
    lo = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 0.0, skin - 1e-9))
    hi = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 0.0, skin + 1e-6))
    assert brute & lo <= _as_set(pairs) <= brute & hi

    # every node moves by just under skin/2: no rebuild, list still covers all contacts
    rng = np.random.default_rng(0)
    d = rng.normal(size=x.shape)
    d *= 0.499 * skin / np.linalg.norm(d, axis=1)[:, None]
    x1 = x + d
    pairs1, rebuilt = nl.update(x1, conn, radius, active, fibre, arc0, arc1)
    assert not rebuilt and nl.n_builds == 1
    touching = set(_all_gaps_below(x1, conn, radius, active, fibre, arc0, arc1, 1.5, 0.0))
    assert touching and touching <= _as_set(pairs1)

    # one node past skin/2 from the build positions: rebuild
    x2 = x1.copy()
    x2[3] = x[3] + A([0.51 * skin, 0, 0])
    _, rebuilt = nl.update(x2, conn, radius, active, fibre, arc0, arc1)
    assert rebuilt and nl.n_builds == 2
    _, rebuilt = nl.update(x2, conn, radius, active, fibre, arc0, arc1)
    assert not rebuilt

    # erosion alone does not rebuild (the contact kernels skip eroded elements) ...
    e = int(pairs1[0, 0])
    active2 = active.copy()
    active2[e] = False
    pairs3, rebuilt = nl.update(x2, conn, radius, active2, fibre, arc0, arc1)
    assert not rebuilt and nl.n_builds == 2
    # ... and the nodes left only to eroded elements (debris) no longer count
    lone = np.setdiff1d(conn[e], conn[active2].ravel())
    if lone.size:
        x3 = x2.copy()
        x3[lone] += 10.0 * skin
        assert not nl.update(x3, conn, radius, active2, fibre, arc0, arc1)[1]
    # an element that comes back needs a rebuild; after one, the eroded element is gone
    assert nl.update(x2, conn, radius, active, fibre, arc0, arc1)[1]
    pairs4, rebuilt = nl.update(x2, conn, radius, active2, fibre, arc0, arc1)
    assert not rebuilt
    nl.invalidate()
    pairs5, rebuilt = nl.update(x2, conn, radius, active2, fibre, arc0, arc1)
    assert rebuilt and e not in pairs5
    # the list is sorted by (i, j), with the gaps of the build
    keys = pairs5[:, 0] * conn.shape[0] + pairs5[:, 1]
    assert np.all(np.diff(keys) > 0)
    for (i, j), g in zip(pairs5[:20], nl.gaps[:20], strict=True):
        _, _, d2 = segment_closest_points(x2[conn[i, 0]], x2[conn[i, 1]], x2[conn[j, 0]],
                                          x2[conn[j, 1]])
        assert g == pytest.approx(np.sqrt(d2) - radius[i] - radius[j], abs=1e-12)


def test_skin_changes_take_effect_at_the_next_build():
    net = fibre_network(20, 30, box=20.0, height=4.0, seed=3)
    x = net[0]
    nl = NeighbourList(skin=0.2, partial_updates=False, affine=False)
    nl.update(*net)
    nl.skin = 2.0  # a larger skin must not stretch the validity of the current list
    x1 = x.copy()
    x1[0] += [0.15, 0.0, 0.0]
    assert nl.update(x1, *net[1:])[1] and nl.built_skin == 2.0
    assert nl.max_displacement == 0.0
    x2 = x1.copy()
    x2[1] += [0.5, 0.0, 0.0]
    assert not nl.update(x2, *net[1:])[1]
    assert nl.max_displacement == pytest.approx(0.5)


def test_neighbour_list_cutoff():
    net = segment_soup(800, box=15.0, seed=9)
    x, conn, radius, active, fibre, arc0, arc1 = net
    nl = NeighbourList(skin=0.2, cutoff=0.3, exclusion_factor=0.0)
    pairs, _ = nl.update(*net)
    true = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 0.0, 0.3))
    assert true <= _as_set(pairs)
    hi = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 0.0, 0.5 + 1e-6))
    assert _as_set(pairs) <= hi


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"skin": 0.0}, "skin"),
        ({"skin": -1.0}, "skin"),
        ({"skin": float("nan")}, "skin"),
        ({"skin": "a"}, "skin"),
        ({"skin": 0.1, "exclusion_factor": -1}, "exclusion_factor"),
        ({"skin": 0.1, "initial_capacity": 0}, "initial_capacity"),
        ({"skin": 0.1, "initial_capacity": 2.5}, "initial_capacity"),
        ({"skin": 0.1, "cutoff": -0.1}, "cutoff"),
        ({"skin": 0.1, "cell_size": 0.0}, "cell_size"),
    ],
)
def test_neighbour_list_validation(kwargs, word):
    with pytest.raises(ValueError, match=word):
        NeighbourList(**kwargs)


def test_neighbour_list_shape_checks():
    net = segment_soup(10, box=3.0)
    nl = NeighbourList(skin=0.1)
    bad = list(net)
    bad[2] = bad[2][:-1]
    with pytest.raises(ValueError, match="radius"):
        nl.update(*bad)
    with pytest.raises(ValueError, match="x must"):
        nl.update(net[0][:, :2], *net[1:])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_partial_updates_keep_the_verlet_invariant(seed):
    """Most fibres drift slowly, a few fly fast (like broken ends snapping back) and one
    element erodes: partial updates keep every pair whose gap at the reference
    positions is within the skin listed (with a gap no larger than the true one), so
    every touching pair is listed at every step; full rebuilds stay rare."""
    net = fibre_network(30, 20, box=14.0, height=2.0, seed=seed)
    x0, conn, radius, active, fibre, arc0, arc1 = net
    active = active.copy()
    skin = 0.3
    nl = NeighbourList(skin=skin)
    nl.update(*net)
    rng = np.random.default_rng(seed)
    n_f = int(fibre.max()) + 1
    vel = rng.normal(scale=0.0005, size=(n_f, 3))
    fast = rng.choice(n_f, 3, replace=False)
    vel[fast] = rng.normal(scale=0.08, size=(3, 3))
    node_fibre = np.empty(x0.shape[0], np.int64)
    node_fibre[conn[:, 0]] = fibre
    node_fibre[conn[:, 1]] = fibre
    x = x0.copy()
    for step in range(120):
        x = x + vel[node_fibre]
        if step == 40:
            active[int(nl.pairs[0, 0])] = False
        pairs, _ = nl.update(x, conn, radius, active, fibre, arc0, arc1)
        listed = _as_set(pairs)
        touching = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1, 1.5, 0.0))
        assert touching <= listed, f"step {step}: contacts missing from the list"
        if step % 10 == 0:
            xr = nl._x_ref
            need = set(_all_gaps_below(xr, conn, radius, active, fibre, arc0, arc1, 1.5,
                                       skin - 1e-9))
            assert need <= listed, f"step {step}: invariant broken"
            keys = pairs[:, 0] * conn.shape[0] + pairs[:, 1]
            assert np.all(np.diff(keys) > 0)
            for (i, j), g in zip(pairs, nl.gaps, strict=True):
                if active[i] and active[j]:
                    _, _, d2 = segment_closest_points(xr[conn[i, 0]], xr[conn[i, 1]],
                                                      xr[conn[j, 0]], xr[conn[j, 1]])
                    assert g <= np.sqrt(d2) - radius[i] - radius[j] + 1e-9
    assert nl.n_partial >= 20
    assert nl.n_builds <= 3


# --------------------------------------------------------------------------- affine motion
def _rotation(th):
    c, s = np.cos(th), np.sin(th)
    return A([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@pytest.mark.parametrize("seed", range(5))
def test_sym3_min_eigenvalue_matches_lapack(seed):
    rng = np.random.default_rng(seed)
    m = rng.normal(size=(3, 3))
    for a in (m + m.T, m @ m.T, np.diag([3.0, 1.0, 2.0]), np.diag([2.0, 2.0, 2.0])):
        assert _sym3_min_eigenvalue(a) == pytest.approx(np.linalg.eigvalsh(a)[0], abs=1e-12)


def test_affine_fit_recovers_a_hand_made_motion():
    """x = F X + c exactly: the fit returns F, c and σ (the least singular value of F);
    nodes re-referenced in the last ``settle`` updates are left out; the thin direction
    of a flat mat (spread below the ridge length) keeps its unit stretch while the
    others are fitted exactly."""
    rng = np.random.default_rng(0)
    X = rng.uniform(0.0, 50.0, size=(3000, 3))
    F_true = _rotation(0.3) @ A([[1.4, 0.1, 0.0], [0.0, 0.9, 0.05], [0.0, 0.0, 1.1]])
    c_true = A([2.0, -1.0, 0.5])
    x = X @ F_true.T + c_true
    live = np.ones(len(X), bool)
    old = np.full(len(X), -100, np.int64)
    F, c, Fi = np.zeros((3, 3)), np.zeros(3), np.zeros((3, 3))
    sig = affine_fit(x, X, live, old, 0, 16, 0.0, F, c, Fi)
    np.testing.assert_allclose(F, F_true, atol=1e-9)
    np.testing.assert_allclose(c, c_true, atol=1e-7)
    np.testing.assert_allclose(Fi @ F, np.eye(3), atol=1e-12)
    assert sig == pytest.approx(np.linalg.svd(F_true, compute_uv=False).min(), rel=1e-9)
    # nodes re-referenced recently (flying debris) do not count; settled ones do
    x_bad = x.copy()
    x_bad[::3] += 40.0
    recent = old.copy()
    recent[::3] = 95
    affine_fit(x_bad, X, live, recent, 100, 16, 0.0, F, c, Fi)
    np.testing.assert_allclose(F, F_true, atol=1e-9)
    affine_fit(x_bad, X, live, recent, 111, 16, 0.0, F, c, Fi)
    assert np.abs(F - F_true).max() > 0.01
    # a flat mat (y spread 0.1 µm), stretched 20 % in x with 1 % of jitter in y, and a
    # ridge of 1 µm: x and z are fitted, y stays unstretched
    Xf = X.copy()
    Xf[:, 1] = rng.uniform(3.0, 3.1, len(X))
    xf = Xf * A([1.2, 1.0, 1.0])
    xf[:, 1] += rng.normal(scale=0.001, size=len(X))
    sig = affine_fit(xf, Xf, live, old, 0, 16, 1.0, F, c, Fi)
    np.testing.assert_allclose(F, np.diag([1.2, 1.0, 1.0]), atol=1e-5)
    assert sig == pytest.approx(1.0, abs=1e-6)
    # too few nodes: the identity
    few = np.zeros(len(X), bool)
    few[:3] = True
    assert affine_fit(x, X, few, old, 0, 16, 0.0, F, c, Fi) == 1.0
    np.testing.assert_array_equal(F, np.eye(3))


@pytest.mark.parametrize("seed", [0, 1])
def test_affine_motion_keeps_the_list(seed):
    """A network stretched 40 % in x, contracted in z, sheared, rotated and translated
    as a whole, with a small random jitter on top: measured from the fitted affine motion
    the list needs no update, and every touching pair is listed at every step; with
    plain displacements it is updated over and over. A few fibres flying off get
    partial updates on top of the bulk motion, without tilting the fit."""
    net = fibre_network(30, 20, box=14.0, height=2.0, seed=seed)
    x0, conn, radius, active, fibre, arc0, arc1 = net
    rng = np.random.default_rng(seed)
    node_fibre = np.empty(x0.shape[0], np.int64)
    node_fibre[conn[:, 0]] = fibre
    node_fibre[conn[:, 1]] = fibre
    n_f = int(fibre.max()) + 1
    for flying in (0, 2):
        vel = np.zeros((n_f, 3))
        vel[rng.choice(n_f, flying, replace=False)] = rng.normal(scale=0.05, size=(flying, 3))
        counts = {}
        for affine in (True, False):
            nl = NeighbourList(skin=0.3, affine=affine)
            nl.update(*net)
            for step in range(1, 101):
                t = step / 100
                F = _rotation(0.4 * t) @ A([[1.0 + 0.4 * t, 0.05 * t, 0.0], [0.0, 1.0, 0.0],
                                            [0.0, 0.0, 1.0 - 0.1 * t]])
                x = x0 @ F.T + A([3.0, -1.0, 2.0]) * t + step * vel[node_fibre]
                x += rng.normal(scale=0.002, size=x.shape)
                pairs, _ = nl.update(x, conn, radius, active, fibre, arc0, arc1)
                touching = set(_all_gaps_below(x, conn, radius, active, fibre, arc0, arc1,
                                               1.5, 0.0))
                assert touching <= _as_set(pairs), f"step {step}: contacts missing"
            counts[affine] = (nl.n_builds, nl.n_partial)
            if affine and flying == 0:
                # the in-plane contraction is seen (shrunk towards 1 by the ridge)
                assert 0.85 < nl.min_stretch < 0.995
        assert counts[True][0] == 1, counts  # never a full rebuild
        assert counts[False][0] + counts[False][1] >= 50, counts
        if flying == 0:
            assert counts[True][1] == 0, counts
        else:
            assert counts[True][1] >= 5, counts  # the flying fibres


@pytest.mark.parametrize("seed", range(4))
def test_merge_new_pairs_sorts_like_a_full_sort(seed):
    """A sorted head and a few unsorted new pairs (a partial update's): merged in order of
    (i, j), the gaps following their pairs."""
    rng = np.random.default_rng(seed)
    n_el = 300
    allp = {(int(a), int(b)) for a, b in rng.integers(0, n_el, size=(900, 2)) if a < b}
    allp = np.array(sorted(allp), dtype=np.int64)
    new = rng.random(len(allp)) < [0.0, 0.05, 0.5, 1.0][seed]
    head, tail = allp[~new], allp[new]
    tail = tail[rng.permutation(len(tail))]
    pairs = np.concatenate([head, tail])
    gaps = (pairs[:, 0] * 1000 + pairs[:, 1]).astype(float)
    merge_new_pairs(pairs, gaps, len(head), len(pairs), n_el)
    np.testing.assert_array_equal(pairs, allp)
    np.testing.assert_array_equal(gaps, allp[:, 0] * 1000.0 + allp[:, 1])
