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
def rotvec_of(r00: float, r01: float, r02: float, r10: float, r11: float, r12: float,
              r20: float, r21: float, r22: float) -> tuple[float, float, float]:
    """Logarithm (rad) of the rotation matrix ``[[r00, r01, r02], …]`` given by its
    entries, via Shepperd's quaternion extraction (robust for every angle up to π).
    Scalars in and out, so that a kernel keeps them in registers."""
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        w = 0.5 * np.sqrt(max(1.0 + tr, 0.0))
        s = 0.25 / w
        x = (r21 - r12) * s
        y = (r02 - r20) * s
        z = (r10 - r01) * s
    elif r00 >= r11 and r00 >= r22:
        x = 0.5 * np.sqrt(max(1.0 + 2.0 * r00 - tr, 0.0))
        s = 0.25 / x
        w = (r21 - r12) * s
        y = (r01 + r10) * s
        z = (r02 + r20) * s
    elif r11 >= r22:
        y = 0.5 * np.sqrt(max(1.0 + 2.0 * r11 - tr, 0.0))
        s = 0.25 / y
        w = (r02 - r20) * s
        x = (r01 + r10) * s
        z = (r12 + r21) * s
    else:
        z = 0.5 * np.sqrt(max(1.0 + 2.0 * r22 - tr, 0.0))
        s = 0.25 / z
        w = (r10 - r01) * s
        x = (r02 + r20) * s
        y = (r12 + r21) * s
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
    return f * x, f * y, f * z


@njit(cache=True, inline="always")
def matrix_to_rotvec(R: np.ndarray, out: np.ndarray) -> None:
    """``out`` (3,) = the logarithm of the rotation matrix ``R`` (3, 3) as a rotation
    vector (rad): :func:`rotvec_of` of its entries."""
    out[0], out[1], out[2] = rotvec_of(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1],
                                       R[1, 2], R[2, 0], R[2, 1], R[2, 2])


@njit(cache=True, inline="always")
def inv_left_jacobian_T(tx: float, ty: float, tz: float, mx: float, my: float,
                        mz: float) -> tuple[float, float, float]:
    """``J_l(θ)^{-T} m`` for θ = (tx, ty, tz) rad, where ``δφ = J_l(θ) δθ`` relates the
    spatial spin of ``exp(W(θ))`` to the variation of θ. ``J_l^{-1} = I − ½W + c W²``
    with ``c = (1 − (t/2)cot(t/2))/t²`` (→ 1/12), so ``J_l^{-T} = I + ½W + c W²``.
    Scalars in and out (registers in a kernel)."""
    t2 = tx * tx + ty * ty + tz * tz
    if t2 < 1e-2:
        # series of (1 − (t/2)cot(t/2))/t², error < 1e-14 for t < 0.1
        c = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    else:
        t = np.sqrt(t2)
        h = 0.5 * t
        c = (1.0 - h * np.cos(h) / np.sin(h)) / t2
    # W m = th × m
    wx = ty * mz - tz * my
    wy = tz * mx - tx * mz
    wz = tx * my - ty * mx
    # W² m = th × (th × m)
    w2x = ty * wz - tz * wy
    w2y = tz * wx - tx * wz
    w2z = tx * wy - ty * wx
    return mx + 0.5 * wx + c * w2x, my + 0.5 * wy + c * w2y, mz + 0.5 * wz + c * w2z


@njit(cache=True, inline="always")
def inv_left_jacobian_T_apply(th: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:
    """``out`` (3,) = ``J_l(θ)^{-T} m`` (:func:`inv_left_jacobian_T`) for θ, m (3,)."""
    out[0], out[1], out[2] = inv_left_jacobian_T(th[0], th[1], th[2], m[0], m[1], m[2])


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
