"""Small-matrix rotation kernels (Numba) used by the beam element and the integrator.

Conventions: rotation matrices ``R`` (3, 3) map reference vectors to current ones;
a spin is *spatial* (left): ``δR = W(δφ) R`` with ``W(a) b = a × b``. References:
Crisfield, *Non-linear FE analysis of solids and structures*, vol. 2, ch. 16–17;
Battini & Pacoste, CMAME 191 (2002) 1755–1789.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def rotvec_to_matrix(tx: float, ty: float, tz: float, out: np.ndarray) -> None:
    """Rodrigues' formula: ``out = exp(W(θ))`` for the rotation vector θ (rad)."""
    t2 = tx * tx + ty * ty + tz * tz
    if t2 < 1e-12:
        # second-order series, exact to O(θ³)
        a = 1.0 - t2 / 6.0
        b = 0.5 - t2 / 24.0
    else:
        t = np.sqrt(t2)
        a = np.sin(t) / t
        b = (1.0 - np.cos(t)) / t2
    out[0, 0] = 1.0 - b * (ty * ty + tz * tz)
    out[1, 1] = 1.0 - b * (tx * tx + tz * tz)
    out[2, 2] = 1.0 - b * (tx * tx + ty * ty)
    out[0, 1] = -a * tz + b * tx * ty
    out[1, 0] = a * tz + b * tx * ty
    out[0, 2] = a * ty + b * tx * tz
    out[2, 0] = -a * ty + b * tx * tz
    out[1, 2] = -a * tx + b * ty * tz
    out[2, 1] = a * tx + b * ty * tz


@njit(cache=True, inline="always")
def matrix_to_rotvec(R: np.ndarray, out: np.ndarray) -> None:
    """Logarithm of a rotation matrix as a rotation vector (rad), via Shepperd's
    quaternion extraction (robust for every angle up to π)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        w = 0.5 * np.sqrt(max(1.0 + tr, 0.0))
        s = 0.25 / w
        x = (R[2, 1] - R[1, 2]) * s
        y = (R[0, 2] - R[2, 0]) * s
        z = (R[1, 0] - R[0, 1]) * s
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        x = 0.5 * np.sqrt(max(1.0 + 2.0 * R[0, 0] - tr, 0.0))
        s = 0.25 / x
        w = (R[2, 1] - R[1, 2]) * s
        y = (R[0, 1] + R[1, 0]) * s
        z = (R[0, 2] + R[2, 0]) * s
    elif R[1, 1] >= R[2, 2]:
        y = 0.5 * np.sqrt(max(1.0 + 2.0 * R[1, 1] - tr, 0.0))
        s = 0.25 / y
        w = (R[0, 2] - R[2, 0]) * s
        x = (R[0, 1] + R[1, 0]) * s
        z = (R[1, 2] + R[2, 1]) * s
    else:
        z = 0.5 * np.sqrt(max(1.0 + 2.0 * R[2, 2] - tr, 0.0))
        s = 0.25 / z
        w = (R[1, 0] - R[0, 1]) * s
        x = (R[0, 2] + R[2, 0]) * s
        y = (R[1, 2] + R[2, 1]) * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    v2 = x * x + y * y + z * z
    if v2 < 1e-4 * w * w:
        # 2·atan(u)/u·(1/w) with u = |v|/w, series to O(u⁸) (relative error < 1e-17)
        u2 = v2 / (w * w)
        f = 2.0 / w * (1.0 - u2 * (1.0 / 3.0 - u2 * (0.2 - u2 * (1.0 / 7.0))))
    else:
        vn = np.sqrt(v2)
        f = 2.0 * np.arctan2(vn, w) / vn
    out[0] = f * x
    out[1] = f * y
    out[2] = f * z


@njit(cache=True, inline="always")
def inv_left_jacobian_T_apply(th: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """``out = J_l(θ)^{-T} m`` where ``δφ = J_l(θ) δθ`` relates the spatial spin of
    ``exp(W(θ))`` to the variation of θ. ``J_l^{-1} = I − ½W + c W²`` with
    ``c = (1 − (t/2)cot(t/2))/t²`` (→ 1/12), so ``J_l^{-T} = I + ½W + c W²``."""
    tx, ty, tz = th[0], th[1], th[2]
    t2 = tx * tx + ty * ty + tz * tz
    if t2 < 1e-2:
        # series of (1 − (t/2)cot(t/2))/t², error < 1e-14 for t < 0.1
        c = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    else:
        t = np.sqrt(t2)
        h = 0.5 * t
        c = (1.0 - h * np.cos(h) / np.sin(h)) / t2
    # W m = th × m
    wx = ty * m[2] - tz * m[1]
    wy = tz * m[0] - tx * m[2]
    wz = tx * m[1] - ty * m[0]
    # W² m = th × (th × m)
    w2x = ty * wz - tz * wy
    w2y = tz * wx - tx * wz
    w2z = tx * wy - ty * wx
    out[0] = m[0] + 0.5 * wx + c * w2x
    out[1] = m[1] + 0.5 * wy + c * w2y
    out[2] = m[2] + 0.5 * wz + c * w2z


@njit(cache=True)
def update_rotations(R: np.ndarray, w: np.ndarray, dt: float) -> None:
    """Incremental update ``R ← exp(W(ω dt)) R`` for every node.

    R : (N, 3, 3) nodal rotation matrices; w : (N, 3) spatial angular velocity, rad/µs.
    """
    dR = np.empty((3, 3))
    tmp = np.empty((3, 3))
    for n in range(R.shape[0]):
        tx = w[n, 0] * dt
        ty = w[n, 1] * dt
        tz = w[n, 2] * dt
        if tx == 0.0 and ty == 0.0 and tz == 0.0:
            continue
        rotvec_to_matrix(tx, ty, tz, dR)
        for i in range(3):
            for j in range(3):
                tmp[i, j] = dR[i, 0] * R[n, 0, j] + dR[i, 1] * R[n, 1, j] + dR[i, 2] * R[n, 2, j]
        for i in range(3):
            for j in range(3):
                R[n, i, j] = tmp[i, j]
