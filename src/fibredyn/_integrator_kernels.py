"""Per-step kernels of the central-difference integrator (Numba).

Central difference / leapfrog (Belytschko, Liu & Moran, *Nonlinear FE for continua
and structures*, 2000, Box 6.1) with mass-proportional damping treated
semi-implicitly:  v⁺ (1 + c) = (1 − c) v⁻ + dt f/m,  c = α dt/2.
Work of every force family is summed as dt·f_n·v̄_n with v̄_n = (v⁻ + v⁺)/2, which
makes the discrete kinetic energy ½m(v⁻² + v⁺²)/2 balance it exactly.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def velocity_update(v, w, f_int, f_con, f_ext, m, J, dt, alpha, v0, w0):
    """In place: v, w (N, 3) from half step n−½ to n+½ under the applied forces
    ``f_ext + f_con − f_int`` (N, 6); m, J (N,) translational/rotary masses.
    The old velocities are copied into v0, w0."""
    c = 0.5 * alpha * dt
    inv = 1.0 / (1.0 + c)
    for n in range(v.shape[0]):
        im = dt / m[n]
        iJ = dt / J[n]
        for k in range(3):
            v0[n, k] = v[n, k]
            w0[n, k] = w[n, k]
            fa = f_ext[n, k] + f_con[n, k] - f_int[n, k]
            v[n, k] = ((1.0 - c) * v[n, k] + im * fa) * inv
            fr = f_ext[n, 3 + k] + f_con[n, 3 + k] - f_int[n, 3 + k]
            w[n, k] = ((1.0 - c) * w[n, k] + iJ * fr) * inv


@njit(cache=True)
def energy_increments(v0, w0, v, w, f_int, f_con, f_ext, m, J, dt, alpha, cmask, react):
    """Work increments of the step and constraint reactions.

    v0, w0 : velocities at n−½; v, w : at n+½ (after constraints), (N, 3).
    cmask : (N, 6) bool, True where a DOF is prescribed. react : (N, 6) out, the
    reaction (mN, mN·µm) needed at prescribed DOFs (zero elsewhere).
    Returns ``(dW_int, dW_con, dW_ext, dW_react, dW_damp, KE)``, nJ; KE at step n.
    """
    dWi = 0.0
    dWc = 0.0
    dWe = 0.0
    dWr = 0.0
    dWd = 0.0
    ke = 0.0
    for n in range(v.shape[0]):
        for k in range(6):
            if k < 3:
                a = v0[n, k]
                b = v[n, k]
                mm = m[n]
            else:
                a = w0[n, k - 3]
                b = w[n, k - 3]
                mm = J[n]
            vb = 0.5 * (a + b)
            ke += 0.25 * mm * (a * a + b * b)
            dWi += dt * f_int[n, k] * vb
            dWc += dt * f_con[n, k] * vb
            dWe += dt * f_ext[n, k] * vb
            if cmask[n, k]:
                r = mm * (b - a) / dt - (f_ext[n, k] + f_con[n, k] - f_int[n, k])
                react[n, k] = r
                dWr += dt * r * vb
            else:
                react[n, k] = 0.0
                dWd += dt * alpha * mm * vb * vb
    return dWi, dWc, dWe, dWr, dWd, ke


@njit(cache=True)
def advance_positions(x, v, dt):
    """x (N, 3) += dt·v."""
    for n in range(x.shape[0]):
        for k in range(3):
            x[n, k] += dt * v[n, k]


@njit(cache=True)
def half_kinetic_energy(v, w, m, J):
    """½ Σ (m v² + J ω²) at the half step, nJ (used by kinetic damping)."""
    ke = 0.0
    for n in range(v.shape[0]):
        ke += 0.5 * m[n] * (v[n, 0] ** 2 + v[n, 1] ** 2 + v[n, 2] ** 2)
        ke += 0.5 * J[n] * (w[n, 0] ** 2 + w[n, 1] ** 2 + w[n, 2] ** 2)
    return ke


@njit(cache=True)
def apply_prescribed(v, w, c_node, c_dof, c_group, g_val, g_kind):
    """Impose prescribed velocities: ``v[node, dof] = g_val[group]`` for every entry
    of a nodal group (``g_kind == 0``); rigid-body entries (kind 1) are set elsewhere."""
    for k in range(c_node.shape[0]):
        g = c_group[k]
        if g_kind[g] != 0:
            continue
        n = c_node[k]
        d = c_dof[k]
        if d < 3:
            v[n, d] = g_val[g]
        else:
            w[n, d - 3] = g_val[g]


@njit(cache=True)
def accumulate_reactions(react, x, c_node, c_dof, c_group, centres, dt, impulse):
    """impulse (G, 6) += dt × (reaction force, moment about the group centre)."""
    for k in range(c_node.shape[0]):
        g = c_group[k]
        n = c_node[k]
        d = c_dof[k]
        r = dt * react[n, d]
        impulse[g, d] += r
        if d < 3:
            rx = x[n, 0] - centres[g, 0]
            ry = x[n, 1] - centres[g, 1]
            rz = x[n, 2] - centres[g, 2]
            if d == 0:
                impulse[g, 4] += rz * r
                impulse[g, 5] -= ry * r
            elif d == 1:
                impulse[g, 3] -= rz * r
                impulse[g, 5] += rx * r
            else:
                impulse[g, 3] += ry * r
                impulse[g, 4] -= rx * r
