"""Per-step kernels of the central-difference integrator (Numba).

Central difference / leapfrog (Belytschko, Liu & Moran, *Nonlinear FE for continua
and structures*, 2000, Box 6.1) with mass-proportional damping treated
semi-implicitly:  v⁺ (1 + c) = (1 − c) v⁻ + dt f/m,  c = α dt/2.
Work of every force family is summed as dt·f_n·v̄_n with v̄_n = (v⁻ + v⁺)/2, which
makes the discrete kinetic energy ½m(v⁻² + v⁺²)/2 balance it exactly.

:func:`leapfrog_step` is one step of the state; :func:`run_steps` runs whole steps of a
:class:`fibredyn.solver.Simulation` (state, beam forces, beam–beam contact, energies,
guard) in blocks, calling the beam and contact kernels.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .contact._block import CI_ALARM, CONTACT_OK, contact_step
from .contact._forces import plane_step
from .elements._beam_kernel import (
    beam_internal_forces,
    beam_internal_forces_serial,
    use_chunked_kernel,
)
from .nodal_forces import add_constant_forces
from .rotations import rotvec_to_matrix, update_rotations


@njit(cache=True)
def local_damping_force(f, v, local):
    """The local (non-viscous) damping force on one DOF, mN or mN·µm:
    ``−λ |f| sign(v)`` (= −λ f sign(f·v)) for the unbalanced force ``f`` and the velocity ``v`` at the
    force's time, applied per DOF component (Cundall 1987; as in PFC, YADE and
    LAMMPS's ``fix damping/cundall``). The callers take v at step n as
    ``v⁻ + ½Δt f/m`` (YADE's second-order form): with the half-step velocity v⁻ alone
    the sign lags by half a step, which near the stability limit (the highest axial
    modes run at ωΔt ≈ 1.6 at safety 0.8, and the damping raises the restoring force by
    1 + λ while a node decelerates) pumps a node on its frictional support into an
    odd–even oscillation (measured: one node at 4 m/s for the whole final settle of a
    10-fibre deposition). It opposes
    the motion with a fixed fraction λ of the unbalanced force whatever the frequency,
    so every mode of a quasi-static settling loses the same share of its energy per
    cycle, and a body moving steadily (f = 0) is not damped."""
    fv = f * v
    if fv > 0.0:
        return -local * f
    if fv < 0.0:
        return local * f
    return 0.0


@njit(cache=True)
def velocity_update(v, w, f_int, f_con, f_ext, m, J, dt, alpha, local, v0, w0):
    """In place: v, w (N, 3) from half step n−½ to n+½ under the applied forces
    ``f_ext + f_con − f_int`` (N, 6); m, J (N,) translational/rotary masses; α the
    mass-proportional damping (1/µs), ``local`` λ the local damping fraction
    (:func:`local_damping_force`, 0 = off). The old velocities are copied into v0, w0."""
    c = 0.5 * alpha * dt
    inv = 1.0 / (1.0 + c)
    for n in range(v.shape[0]):
        im = dt / m[n]
        iJ = dt / J[n]
        for k in range(3):
            v0[n, k] = v[n, k]
            w0[n, k] = w[n, k]
            fa = f_ext[n, k] + f_con[n, k] - f_int[n, k]
            fr = f_ext[n, 3 + k] + f_con[n, 3 + k] - f_int[n, 3 + k]
            if local > 0.0:
                fa += local_damping_force(fa, v[n, k] + 0.5 * im * fa, local)
                fr += local_damping_force(fr, w[n, k] + 0.5 * iJ * fr, local)
            v[n, k] = ((1.0 - c) * v[n, k] + im * fa) * inv
            w[n, k] = ((1.0 - c) * w[n, k] + iJ * fr) * inv


@njit(cache=True)
def energy_increments(v0, w0, v, w, f_int, f_con, f_ext, m, J, dt, alpha, local, cmask,
                      react):
    """Work increments of the step and constraint reactions (``dW_damp``: the work of
    the mass-proportional damping α and of the local damping λ on the free DOFs).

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
                if local > 0.0:
                    fk = f_ext[n, k] + f_con[n, k] - f_int[n, k]
                    # the velocity of the sign as in velocity_update (same operations)
                    vt = a + 0.5 * (dt / mm) * fk
                    dWd -= dt * local_damping_force(fk, vt, local) * vb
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


@njit(cache=True)
def _rigid_velocities(x, v, w, rb_ptr, rb_nodes, rb_V, rb_c, dt):
    """Nodal velocities of the rigid bodies from their body velocities ``rb_V`` (B, 6)
    (translation of the reference point ``rb_c`` (B, 3) and spin, rad/µs), then
    ``rb_c += dt·V``. With a spin the offsets are rotated exactly over the step
    (``v = V + (Q r − r)/dt``, Q = exp(W(ω dt)); not V + ω × r, which would stretch the
    body by √(1 + (ω dt)²) per step). rb_nodes[rb_ptr[b]:rb_ptr[b + 1]]: body b's nodes."""
    Q = np.empty((3, 3))
    for b in range(rb_V.shape[0]):
        V0 = rb_V[b, 0]
        V1 = rb_V[b, 1]
        V2 = rb_V[b, 2]
        W0 = rb_V[b, 3]
        W1 = rb_V[b, 4]
        W2 = rb_V[b, 5]
        spin = not (W0 == 0.0 and W1 == 0.0 and W2 == 0.0)
        if spin:
            rotvec_to_matrix(W0 * dt, W1 * dt, W2 * dt, Q)
        for k in range(rb_ptr[b], rb_ptr[b + 1]):
            n = rb_nodes[k]
            if spin:
                r0 = x[n, 0] - rb_c[b, 0]
                r1 = x[n, 1] - rb_c[b, 1]
                r2 = x[n, 2] - rb_c[b, 2]
                v[n, 0] = V0 + ((r0 * Q[0, 0] + r1 * Q[0, 1] + r2 * Q[0, 2]) - r0) / dt
                v[n, 1] = V1 + ((r0 * Q[1, 0] + r1 * Q[1, 1] + r2 * Q[1, 2]) - r1) / dt
                v[n, 2] = V2 + ((r0 * Q[2, 0] + r1 * Q[2, 1] + r2 * Q[2, 2]) - r2) / dt
            else:
                v[n, 0] = V0
                v[n, 1] = V1
                v[n, 2] = V2
            w[n, 0] = W0
            w[n, 1] = W1
            w[n, 2] = W2
        rb_c[b, 0] = rb_c[b, 0] + dt * V0
        rb_c[b, 1] = rb_c[b, 1] + dt * V1
        rb_c[b, 2] = rb_c[b, 2] + dt * V2


@njit(cache=True)
def _kinetic_damping(v, w, v0, w0, m, J, cmask, ke_half_prev):
    """Dynamic relaxation: when the half-step kinetic energy falls below the last one,
    zero the free velocities. Returns ``(removed, ke_half)``: the energy taken out,
    Σ m (v_pred − 0)·(v⁻ + 0)/2 over the free DOFs (nJ), and the new half-step energy."""
    ke_half = half_kinetic_energy(v, w, m, J)
    removed = 0.0
    if ke_half < ke_half_prev:
        sv = 0.0
        sw = 0.0
        for n in range(v.shape[0]):
            for k in range(3):
                if not cmask[n, k]:
                    sv += m[n] * v[n, k] * v0[n, k]
                    v[n, k] = 0.0
                if not cmask[n, 3 + k]:
                    sw += J[n] * w[n, k] * w0[n, k]
                    w[n, k] = 0.0
        removed = 0.5 * (sv + sw)
        ke_half = half_kinetic_energy(v, w, m, J)
    return removed, ke_half


@njit(cache=True)
def leapfrog_step(x, v, w, R, f_int, f_con, f_ext, m, J, dt, alpha, local, v0, w0,
                  c_node, c_dof, c_group, g_val, g_kind, cmask, react, g_centre, impulse,
                  rb_group, rb_ptr, rb_nodes, rb_V, rb_c, kinetic_damping, ke_half_prev):
    """One whole central-difference step of the state, in the order of the solver:
    velocities n−½ → n+½ (:func:`velocity_update`), prescribed nodal velocities
    (:func:`apply_prescribed`), rigid-body velocities (:func:`_rigid_velocities`; their
    body velocities ``rb_V`` set by the caller), kinetic damping, work increments and
    reactions (:func:`energy_increments`), reaction impulses about the group centres
    (the rigid bodies' centres ``rb_c`` copied into ``g_centre[rb_group]`` first),
    positions and rotations n → n+1. The forces are those at step n.

    Returns ``(dW_int, dW_con, dW_ext, dW_react, dW_damp, KE, removed, ke_half)``, nJ:
    ``removed`` is the kinetic-damping reset's energy, ``ke_half`` the half-step kinetic
    energy for the next reset test (``ke_half_prev`` when kinetic damping is off)."""
    velocity_update(v, w, f_int, f_con, f_ext, m, J, dt, alpha, local, v0, w0)
    apply_prescribed(v, w, c_node, c_dof, c_group, g_val, g_kind)
    _rigid_velocities(x, v, w, rb_ptr, rb_nodes, rb_V, rb_c, dt)
    removed = 0.0
    ke_half = ke_half_prev
    if kinetic_damping:
        removed, ke_half = _kinetic_damping(v, w, v0, w0, m, J, cmask, ke_half_prev)
    dWi, dWc, dWe, dWr, dWd, ke = energy_increments(
        v0, w0, v, w, f_int, f_con, f_ext, m, J, dt, alpha, local, cmask, react)
    for b in range(rb_group.shape[0]):
        g = rb_group[b]
        g_centre[g, 0] = rb_c[b, 0]
        g_centre[g, 1] = rb_c[b, 1]
        g_centre[g, 2] = rb_c[b, 2]
    accumulate_reactions(react, x, c_node, c_dof, c_group, g_centre, dt, impulse)
    advance_positions(x, v, dt)
    update_rotations(R, w, dt)
    return dWi, dWc, dWe, dWr, dWd, ke, removed, ke_half


@njit(cache=True)
def assemble_loads(f_ext, l_node, l_dof, l_load, mags):
    """``f_ext`` (N, 6) = Σ over the load entries of ``mags[l_load]`` at
    ``(l_node, l_dof)``, loads in order (mN, mN·µm)."""
    f_ext[:, :] = 0.0
    for k in range(l_node.shape[0]):
        f_ext[l_node[k], l_dof[k]] += mags[l_load[k]]


# ----------------------------------------------------------------------- blocks of steps
#: indices of the energy array of :func:`run_steps` (the order of solver.ENERGY_KEYS)
E_KIN, E_STRAIN, E_PLASTIC, E_INT, E_EXT, E_REACT, E_CWORK, E_CSTORED, E_FRIC, E_DAMP, \
    E_CDAMP = range(11)
#: float scalars ``sc`` of :func:`run_steps`: time (µs), time since the last history
#: sample (µs), last half-step kinetic energy (nJ), runaway factor, initial energy (nJ)
S_T, S_IMPULSE_T, S_KE_HALF, S_RUNAWAY, S_E0 = range(5)
#: integer scalars ``si``: step number, new failures of the last step, Numba threads,
#: whether ``l_prev`` holds the assembled load magnitudes
I_STEP, I_NF, I_THREADS, I_LOADS = range(4)
#: how a block ended: every step complete and nothing due (BLOCK_DONE); the last step's
#: forces complete, its breaks / guard / history / outputs due in Python (BLOCK_TAIL);
#: the last step's beam forces done, its contact forces (and all after) due in Python
#: (BLOCK_CONTACT)
BLOCK_DONE, BLOCK_TAIL, BLOCK_CONTACT = 0, 1, 2


@njit(cache=True)
def run_steps(n_max, history_every, x, v, w, R, f_int, f_con, f_ext, react, m, J, dt, alpha,
              local, v0, w0, c_node, c_dof, c_group, g_val, g_kind, cmask, g_centre, impulse,
              rb_group, rb_ptr, rb_nodes, rb_V, rb_c, kinetic_damping,
              dyn_g, val_g, dyn_rb, dyn_rd, val_rb, beam, es, en, pot, sc, si,
              has_contact, c_arr, c_cs, c_ci, has_plane, p_arr, p_cs, p_ci,
              val_l, l_node, l_dof, l_load, l_prev, pull, watch):
    """Up to ``n_max`` whole steps of :class:`fibredyn.solver.Simulation` in one call: the
    prescribed velocities of each step from tables, :func:`leapfrog_step`, the energy
    sums, time and step, the potentials of the energy balance, the beam forces, the
    beam–beam contact (:func:`fibredyn.contact._block.contact_step`) and the runaway
    guard, in the order of the Python step. Returns ``(steps, how)``, ``how`` one of
    BLOCK_DONE / BLOCK_TAIL / BLOCK_CONTACT: the block stops after a step with a new
    failure or a stale neighbour list (BLOCK_CONTACT, before the contact forces), a
    penetration alarm, a failed guard, a watched reaction past its bound or a history
    sample due (BLOCK_TAIL).

    Prescribed values: step ``i`` sets ``g_val[dyn_g[j]] = val_g[i, j]`` (nodal motions,
    µm/µs or rad/µs) and ``rb_V[dyn_rb[j], dyn_rd[j]] = val_rb[i, j]`` (rigid bodies).
    ``beam``: :meth:`fibredyn.elements.beam.BeamForces.kernel_arrays` (conn, e0, L0,
    radius, mat, props, table, ntab, shear_k, qy, qz, qw, w1, part, ``check_fail``
    (erosion on/off) and the element kernel's ``active`` flags: the state's, or a copy
    without skipped elements; contact uses the state's); ``es``: the element state (eps_p, alpha, yielded,
    active, f_el, el_out). ``en`` (11,): the energies (nJ, E_* indices); ``pot`` (5,):
    strain energy, plastic work, contact stored, friction and contact damping work at
    the start of the step's forces; ``sc``/``si``: the S_*/I_* scalars; all updated in
    place.
    ``c_arr, c_cs, c_ci``: the beam-contact record (:mod:`fibredyn.contact._block`),
    used when ``has_contact``; ``p_arr, p_cs, p_ci``: a rigid plane's record
    (:func:`fibredyn.contact._forces.plane_step`), used when ``has_plane``, after the beam
    contact (the providers' order). Point loads: ``val_l[i]`` the magnitudes at the end
    of step ``i`` (mN, mN·µm), assembled into ``f_ext`` (:func:`assemble_loads`) when
    they differ from ``l_prev`` (updated; ``si[I_LOADS]`` = 1 once it holds the
    assembled ones). ``pull`` = (nodes, dofs, forces, x_start) (Q,): constant nodal
    forces after the plane (:func:`fibredyn.nodal_forces.add_constant_forces`, a
    :class:`~fibredyn.nodal_forces.ConstantForces` provider; their work is stored
    energy). ``watch`` = (nodes, dofs, bounds, sources) (W,): the block stops after a
    step at which ``react[nodes[k], dofs[k]]`` (source 0) or ``−f_con[nodes[k],
    dofs[k]]`` (source 1) is below ``bounds[k]`` (mN, mN·µm) for some k
    (:class:`fibredyn.solver.WatchedOutput`). Other arrays as for
    :func:`leapfrog_step`."""
    (b_conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, w1, part,
     check_fail, b_active) = beam
    eps_p, alpha_s, yielded, active, f_el, el_out = es
    q_node, q_dof, q_f, q_x0 = pull
    w_node, w_dof, w_bound, w_src = watch
    chunked = use_chunked_kernel(b_conn.shape[0], w1.shape[0])
    k = 0
    while k < n_max:
        for j in range(dyn_g.shape[0]):
            g_val[dyn_g[j]] = val_g[k, j]
        for j in range(dyn_rb.shape[0]):
            rb_V[dyn_rb[j], dyn_rd[j]] = val_rb[k, j]
        dWi, dWc, dWe, dWr, dWd, ke, removed, ke_half = leapfrog_step(
            x, v, w, R, f_int, f_con, f_ext, m, J, dt, alpha, local, v0, w0, c_node, c_dof,
            c_group, g_val, g_kind, cmask, react, g_centre, impulse, rb_group, rb_ptr,
            rb_nodes, rb_V, rb_c, kinetic_damping, sc[S_KE_HALF])
        sc[S_KE_HALF] = ke_half
        en[E_INT] += dWi
        en[E_CWORK] += dWc
        en[E_EXT] += dWe
        en[E_REACT] += dWr
        en[E_DAMP] += dWd + removed
        en[E_KIN] = ke
        sc[S_IMPULSE_T] += dt
        sc[S_T] += dt
        si[I_STEP] += 1
        k += 1
        pot[0] = en[E_STRAIN]
        pot[1] = en[E_PLASTIC]
        pot[2] = en[E_CSTORED]
        pot[3] = en[E_FRIC]
        pot[4] = en[E_CDAMP]
        # beam forces (BeamForces.compute)
        if chunked:
            U, dWp, nf = beam_internal_forces(
                x, R, b_conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw,
                eps_p, alpha_s, yielded, b_active, check_fail, f_el, el_out, w1, part,
                f_int)
        else:
            U, dWp, nf = beam_internal_forces_serial(
                x, R, b_conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw,
                eps_p, alpha_s, yielded, b_active, check_fail, f_el, el_out, w1, part,
                f_int)
        en[E_STRAIN] = U
        en[E_PLASTIC] += dWp
        si[I_NF] = nf
        f_con[:, :] = 0.0
        if nf > 0:
            return k, BLOCK_CONTACT
        stored = 0.0
        if has_contact:
            how, st, fric, damp = contact_step(x, v, w, active, dt, sc[S_T], si[I_STEP],
                                               si[I_THREADS], f_con, c_arr, c_cs, c_ci)
            if how != CONTACT_OK:
                return k, BLOCK_CONTACT
            stored += st
            en[E_FRIC] += fric
            en[E_CDAMP] += damp
        if has_plane:
            st, fric, damp = plane_step(x, v, m, dt, f_con, p_arr, p_cs, p_ci)
            stored += st
            en[E_FRIC] += fric
            en[E_CDAMP] += damp
        if q_node.shape[0] > 0:
            stored += add_constant_forces(f_con, x, q_node, q_dof, q_f, q_x0)
        en[E_CSTORED] = stored
        if val_l.shape[1] > 0:
            same = si[I_LOADS] != 0
            if same:
                for j in range(val_l.shape[1]):
                    if val_l[k - 1, j] != l_prev[j]:
                        same = False
                        break
            if not same:
                assemble_loads(f_ext, l_node, l_dof, l_load, val_l[k - 1])
                l_prev[:] = val_l[k - 1]
                si[I_LOADS] = 1
        # the guard (Simulation._guard): its failure is diagnosed in Python
        ke = en[E_KIN]
        if not (np.isfinite(ke) and np.isfinite(en[E_STRAIN])):
            return k, BLOCK_TAIL
        if si[I_STEP] % 10 == 0:
            e_in = (abs(en[E_EXT]) + abs(en[E_REACT]) + abs(sc[S_E0]) + abs(en[E_CSTORED])
                    + 1e-30)
            if ke + en[E_STRAIN] > sc[S_RUNAWAY] * e_in and ke + en[E_STRAIN] > 1e-12:
                return k, BLOCK_TAIL
        if has_contact and c_ci[CI_ALARM] != 0:
            return k, BLOCK_TAIL
        for j in range(w_node.shape[0]):
            if w_src[j] == 0:
                wv = react[w_node[j], w_dof[j]]
            else:  # the contact force, negated
                wv = -f_con[w_node[j], w_dof[j]]
            if wv < w_bound[j]:
                return k, BLOCK_TAIL
        if si[I_STEP] % history_every == 0:
            return k, BLOCK_TAIL
    return k, BLOCK_DONE
