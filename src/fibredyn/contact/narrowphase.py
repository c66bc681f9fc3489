"""Segment–segment narrow phase for capsule (beam) contact.

Each 2-node beam element is a capsule: the segment between its nodes swept by a
sphere of the element radius. Two capsules touch when the distance between their
segments is below the sum of the radii.

* :func:`segment_closest_points` — closest points of two 3D segments, robust to
  parallel, collinear, overlapping and zero-length segments.
* :func:`narrowphase` — for a list of candidate element pairs, the closest-point
  parameters, the gap and the contact normal.

Units: µm (coordinates, radii, gaps). No forces are computed here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# |d1 x d2|^2 <= PARALLEL_TOL * |d1|^2 |d2|^2  ->  treated as parallel (sin^2 of the angle).
PARALLEL_TOL = 1e-12
# |d|^2 <= DEGENERATE_TOL * (|d1|^2 + |d2|^2 + |p0 - q0|^2)  ->  segment treated as a point.
DEGENERATE_TOL = 1e-24


@njit(cache=True, inline="always")
def _clamp01(v):
    if v < 0.0:
        return 0.0
    if v > 1.0:
        return 1.0
    return v


@njit(cache=True, inline="always")
def _closest(d1x, d1y, d1z, d2x, d2y, d2z, rx, ry, rz):
    """Scalar core of :func:`segment_closest_points`.

    Takes ``d1 = p1 - p0``, ``d2 = q1 - q0``, ``r = p0 - q0``; returns ``(s, t, dx, dy, dz)``
    with ``(dx, dy, dz) = P(s) - Q(t)``.
    """
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    f = d2x * rx + d2y * ry + d2z * rz
    scale = a + e + rx * rx + ry * ry + rz * rz
    tiny = DEGENERATE_TOL * scale
    p_point = a <= tiny
    q_point = e <= tiny

    if p_point and q_point:
        s = 0.0
        t = 0.0
    elif p_point:
        s = 0.0
        t = _clamp01(f / e)
    elif q_point:
        t = 0.0
        s = _clamp01(-c / a)
    else:
        denom = a * e - b * b  # |d1 x d2|^2 (Lagrange identity), >= 0 up to rounding
        if denom <= PARALLEL_TOL * a * e:
            # Parallel: interval of Q projected on P's parameter.
            u0 = -c / a
            u1 = (b - c) / a
            lo = min(u0, u1)
            hi = max(u0, u1)
            lo_c = max(lo, 0.0)
            hi_c = min(hi, 1.0)
            if lo_c <= hi_c:
                s = 0.5 * (lo_c + hi_c)
            elif hi < 0.0:
                s = 0.0
            else:
                s = 1.0
            t = _clamp01((b * s + f) / e)
        else:
            s = _clamp01((b * f - c * e) / denom)
            tn = b * s + f
            if tn <= 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif tn >= e:
                t = 1.0
                s = _clamp01((b - c) / a)
            else:
                t = tn / e

    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    return s, t, dx, dy, dz


@njit(cache=True, inline="always")
def edge_vectors(x, a, b, c, d):
    """``x[b] − x[a]`` and ``x[d] − x[c]`` as six scalars (no array views)."""
    return (x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2],
            x[d, 0] - x[c, 0], x[d, 1] - x[c, 1], x[d, 2] - x[c, 2])


@njit(cache=True, inline="always")
def closest_of_nodes(x, a, b, c, d):
    """:func:`segment_closest_points` of segments (x[a], x[b]) and (x[c], x[d]), reading
    the coordinates straight from x (N, 3): no array views in the per-pair loops."""
    s, t, dx, dy, dz = _closest(
        x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2],
        x[d, 0] - x[c, 0], x[d, 1] - x[c, 1], x[d, 2] - x[c, 2],
        x[a, 0] - x[c, 0], x[a, 1] - x[c, 1], x[a, 2] - x[c, 2],
    )
    return s, t, dx * dx + dy * dy + dz * dz


@njit(cache=True)
def segment_closest_points(p0, p1, q0, q1):
    """Closest points of segments ``P(s) = p0 + s (p1 - p0)`` and ``Q(t) = q0 + t (q1 - q0)``.

    Parameters
    ----------
    p0, p1, q0, q1 : (3,) float64, µm
        End points of the two segments.

    Returns
    -------
    s, t : float
        Parameters in ``[0, 1]`` of the closest points on P and Q.
    d2 : float
        Squared distance ``|P(s) - Q(t)|^2`` (µm²), ``>= 0``.

    Notes
    -----
    * A segment with ``|d|^2 <= 1e-24 (|d1|^2 + |d2|^2 + |p0 - q0|^2)`` (zero length, or
      shorter than 1e-12 of the problem's length scale) is treated as the point at its
      first end (parameter 0).
    * (Nearly) parallel segments (``|d1 x d2|^2 <= 1e-12 |d1|^2 |d2|^2``): if their
      projections overlap, the midpoints of the overlap interval on each segment are
      returned, so the result moves continuously when one slides along the other;
      otherwise the nearest end points. Within this tolerance (tilt ``sin <= 1e-6``) the
      returned distance may exceed the exact minimum by at most ~1e-6 × the longer
      segment's length; elsewhere it is the exact minimum up to rounding.
    * No division by a quantity that can be ~0; the result is always finite for finite
      input.
    """
    s, t, dx, dy, dz = _closest(
        p1[0] - p0[0],
        p1[1] - p0[1],
        p1[2] - p0[2],
        q1[0] - q0[0],
        q1[1] - q0[1],
        q1[2] - q0[2],
        p0[0] - q0[0],
        p0[1] - q0[1],
        p0[2] - q0[2],
    )
    return s, t, dx * dx + dy * dy + dz * dz


@njit(cache=True)
def _perpendicular_unit(dx, dy, dz, out):
    """Deterministic unit vector perpendicular to ``(dx, dy, dz)`` into ``out``; ``+z`` if zero."""
    ax = abs(dx)
    ay = abs(dy)
    az = abs(dz)
    # cross with the coordinate axis least aligned with d
    if ax <= ay and ax <= az:
        cx, cy, cz = 0.0, -dz, dy  # d x e_x
    elif ay <= az:
        cx, cy, cz = dz, 0.0, -dx  # d x e_y
    else:
        cx, cy, cz = -dy, dx, 0.0  # d x e_z
    n = np.sqrt(cx * cx + cy * cy + cz * cz)
    if n > 0.0:
        out[0] = cx / n
        out[1] = cy / n
        out[2] = cz / n
    else:
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 1.0


@njit(cache=True)
def narrowphase(x, conn, radius, pairs, n_pairs, out_s, out_t, out_gap, out_normal):
    """Closest points, gaps and normals for candidate element pairs.

    Parameters
    ----------
    x : (N, 3) float64, µm
        Current node coordinates.
    conn : (E, 2) int64
        Element connectivity (node indices).
    radius : (E,) float64, µm
        Element (capsule) radii.
    pairs : (P, 2) int64
        Candidate pairs ``(i, j)``; only ``pairs[:n_pairs]`` are used.
    n_pairs : int
        Number of pairs to process.
    out_s, out_t : (>= n_pairs,) float64
        Closest-point parameters in ``[0, 1]`` on element ``i`` (from node ``conn[i, 0]``
        to ``conn[i, 1]``) and on element ``j``.
    out_gap : (>= n_pairs,) float64, µm
        ``distance - (radius[i] + radius[j])``; negative means penetration.
    out_normal : (>= n_pairs, 3) float64
        Unit normal pointing from the closest point on ``j`` to the one on ``i``. When
        the segments intersect (distance <= 1e-12 × the local length scale) it is a
        deterministic unit vector perpendicular to element ``i``.

    Returns
    -------
    int
        The number of pairs written, ``n_pairs``.
    """
    for k in range(n_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        a0 = conn[i, 0]
        b0 = conn[j, 0]
        ex, ey, ez, fx, fy, fz = edge_vectors(x, a0, conn[i, 1], b0, conn[j, 1])
        s, t, dx, dy, dz = _closest(
            ex, ey, ez, fx, fy, fz, x[a0, 0] - x[b0, 0], x[a0, 1] - x[b0, 1], x[a0, 2] - x[b0, 2]
        )
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        length = np.sqrt(max(ex * ex + ey * ey + ez * ez, fx * fx + fy * fy + fz * fz))
        out_s[k] = s
        out_t[k] = t
        out_gap[k] = dist - (radius[i] + radius[j])
        if dist > 1e-12 * length and dist > 0.0:
            out_normal[k, 0] = dx / dist
            out_normal[k, 1] = dy / dist
            out_normal[k, 2] = dz / dist
        else:
            _perpendicular_unit(ex, ey, ez, out_normal[k])
    return n_pairs
