"""Breakable bonds of the bonded contact mode (issue 17): the cohesive law, the
verification pulls, unbreakable bonds against the welds of the earlier version bit
for bit, checkpoints and the [junctions] configuration."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from fibredyn import verify
from fibredyn.bc import Fixed, NodalMotion
from fibredyn.config import CaseConfig, ConfigError, apply_overrides, default_config_text
from fibredyn.contact import beam_contact as bc_mod
from fibredyn.contact._bonds import bond_damage, bond_damage_moments, bond_forces, bond_reference
from fibredyn.contact._forces import _distribute
from fibredyn.contact.beam_contact import BeamContact
from fibredyn.contact.bonds import BondLaw
from fibredyn.materials import ElastoPlastic
from fibredyn.model import Model
from fibredyn.rotations import rotvec_to_matrix
from fibredyn.solver import CentralDifference, Simulation
from fibredyn.verify import bonds as vb
from fibredyn.verify import setups as su


# ---------------------------------------------------------------------------- the law
def _integrate(law: np.ndarray, kn: float, ks: float, en: float, es: float, n: int = 40000):
    """Proportional separation (δ_n, δ_s) = λ (en, es) to full damage: dissipated work
    Σ Δd ½(k_n δ_n² + k_s δ_s²) (nJ), peak forces (mN)."""
    lam_max = 0.2
    d_old, work, peak = 0.0, 0.0, (0.0, 0.0)
    for lam in np.linspace(0.0, lam_max, n + 1)[1:]:
        dn, ds = lam * en, lam * es
        d, _ = bond_damage(dn, ds, kn, ks, law)
        d = max(d_old, d)
        work += (d - d_old) * 0.5 * (kn * dn * dn + ks * ds * ds)
        d_old = d
        fn, fs = (1 - d) * kn * dn, (1 - d) * ks * ds
        if np.hypot(fn, fs) > np.hypot(*peak):
            peak = (fn, fs)
        if d >= 1.0:
            break
    return work, peak, d_old


@pytest.mark.parametrize("angle", [0.0, 30.0, 45.0, 70.0, 90.0])
def test_mixed_mode_energy_is_bk_and_onset_quadratic(angle):
    N, S, Gn, Gs, eta = 0.01, 0.02, 2e-4, 6e-4, 2.0
    law = np.array([N, S, Gn, Gs, eta])
    kn, ks = 1.5, 0.9
    en, es = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    work, (fn, fs), d = _integrate(law, kn, ks, en, es)
    assert d == 1.0
    B = ks * es**2 / (kn * en**2 + ks * es**2)
    gc = Gn + (Gs - Gn) * B**eta  # Benzeggagh–Kenane
    assert work == pytest.approx(gc, rel=2e-3)
    assert (fn / N) ** 2 + (fs / S) ** 2 == pytest.approx(1.0, rel=2e-3)  # quadratic onset


def test_damage_zero_below_onset_and_without_opening():
    law = np.array([0.01, 0.01, 1e-4, 1e-4, 2.0])
    assert bond_damage(0.0, 0.0, 1.0, 1.0, law)[0] == 0.0
    assert bond_damage(0.005, 0.0, 1.0, 1.0, law)[0] == 0.0  # F = 0.005 < N
    assert bond_damage(0.03, 0.0, 1.0, 1.0, law)[0] == 1.0  # beyond 2G/N = 0.02 µm


def test_bond_law_validation_names_the_field():
    with pytest.raises(ValueError, match=r"junctions\.normal_energy"):
        BondLaw(normal_strength=0.01, shear_strength=0.01, shear_energy=1e-4)
    with pytest.raises(ValueError, match=r"junctions\.shear_strength|junctions\.normal_strength"):
        BondLaw(normal_strength=0.01)
    with pytest.raises(ValueError, match=r"junctions\.bonding"):
        BondLaw(bonding="sometimes")
    law = BondLaw(normal_strength=0.01, shear_strength=0.01, normal_energy=1e-5,
                  shear_energy=1e-3)
    with pytest.raises(ValueError, match=r"junctions\.normal_energy = 1e-05: must exceed"):
        law.check_stiffness(np.array([1.0]), np.array([1.0]))  # G < N²/(2k) = 5e-5


# ---------------------------------------------------------------------------- verification
@pytest.mark.parametrize("name", ["contact_bond_normal_peak", "contact_bond_normal_energy",
                                  "contact_bond_shear_peak", "contact_bond_shear_energy"])
def test_bond_pull_quick(name):
    r = verify.run_case(name, quick=True)
    assert r.passed, r


@pytest.mark.slow
@pytest.mark.parametrize("name", ["contact_bond_normal_peak", "contact_bond_normal_energy",
                                  "contact_bond_shear_peak", "contact_bond_shear_energy"])
def test_bond_pull_independent_of_dt_and_mesh(name):
    r = verify.run_case(name, quick=False)
    assert r.passed, r
    assert len(r.details["runs"]) == 4


def test_bond_pull_balances_energy_and_falls_back_to_friction():
    """Work put in by the pull = bond damage work (+ friction after the break); the
    solver's energy balance closes; the broken pair is frictional afterwards."""
    sim, contact, t_end = vb.bond_pull_simulation("x")
    sim.run(t_end=t_end)
    h = sim.histories()
    assert len(contact.bond_breaks) == 1 and contact.bond_breaks[0]["mode_mixity"] > 0.9
    assert h["bond_damage_work"][-1] == pytest.approx(vb.BOND_LAW["shear_energy"], rel=0.05)
    assert h["energy_error"][-1] < 0.02
    assert contact.bond_counts()["n_bonds_broken"] == 1
    # the crossing still touches (1 pm overlap): a frictional contact now
    assert contact.fric_keys.size == 1


def test_bond_checkpoint_resumes_bit_for_bit():
    ref, _, t_end = vb.bond_pull_simulation("y")
    ref.run(t_end=t_end)
    sim, contact, _ = vb.bond_pull_simulation("y")
    sim.run(t_end=0.5 * t_end)
    arr, meta = sim.get_checkpoint()
    sim2, contact2, _ = vb.bond_pull_simulation("y")
    sim2.restore_checkpoint(arr, meta)
    sim2.run(t_end=t_end)
    assert np.array_equal(sim2.state.x, ref.state.x)
    assert sim2.state.energy["bond_damage_work"] == ref.state.energy["bond_damage_work"]
    assert len(contact2.bond_breaks) == 1


# ---------------------------------------------------------------------------- welds of old
@njit(cache=True)
def _legacy_bond_forces(x, v, w, conn, radius, active, m_el, bi, bj, bs, bt, brest, bspring,
                        n_bonds, dt, k_scale, kt_ratio, f_con):
    """The bond kernel of the version before breakable bonds (welds), verbatim."""
    stored = 0.0
    sp = np.empty(3)
    n = np.empty(3)
    vt = np.empty(3)
    wi = np.empty(3)
    wj = np.empty(3)
    for k in range(n_bonds):
        i = bi[k]
        j = bj[k]
        if not (active[i] and active[j]):
            continue
        a = conn[i, 0]
        b = conn[i, 1]
        c = conn[j, 0]
        d = conn[j, 1]
        s = bs[k]
        t = bt[k]
        dist2 = 0.0
        for q in range(3):
            n[q] = ((1.0 - s) * x[a, q] + s * x[b, q]) - ((1.0 - t) * x[c, q] + t * x[d, q])
            dist2 += n[q] * n[q]
        dist = np.sqrt(dist2)
        if dist < 1e-15:
            continue
        for q in range(3):
            n[q] /= dist
        mi = m_el[i]
        mj = m_el[j]
        kn = k_scale * mi * mj / ((mi + mj) * dt * dt)
        ext = dist - brest[k]
        fn = -kn * ext if ext > 0.0 else 0.0
        stored += 0.5 * kn * ext * ext if ext > 0.0 else 0.0
        vn = 0.0
        for q in range(3):
            sp[q] = bspring[k, q]
        sn = sp[0] * n[0] + sp[1] * n[1] + sp[2] * n[2]
        for q in range(3):
            sp[q] -= sn * n[q]
        for q in range(3):
            vt[q] = ((1.0 - s) * v[a, q] + s * v[b, q]) - ((1.0 - t) * v[c, q] + t * v[d, q])
            wi[q] = (1.0 - s) * w[a, q] + s * w[b, q]
            wj[q] = (1.0 - t) * w[c, q] + t * w[d, q]
        ri = radius[i]
        rj = radius[j]
        vt[0] += -ri * (wi[1] * n[2] - wi[2] * n[1]) - rj * (wj[1] * n[2] - wj[2] * n[1])
        vt[1] += -ri * (wi[2] * n[0] - wi[0] * n[2]) - rj * (wj[2] * n[0] - wj[0] * n[2])
        vt[2] += -ri * (wi[0] * n[1] - wi[1] * n[0]) - rj * (wj[0] * n[1] - wj[1] * n[0])
        for q in range(3):
            vn += vt[q] * n[q]
        kt = kt_ratio * kn
        for q in range(3):
            sp[q] += kt * dt * (vt[q] - vn * n[q])
            bspring[k, q] = sp[q]
        stored += 0.5 * (sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2) / kt
        _distribute(f_con, a, b, c, d, s, t, radius[i], radius[j], fn, n, sp, 0,
                    f_con.shape[0])
    return stored


def _legacy(x, v, w, R, conn, radius, active, m_el, j_el, bi, bj, bs, bt, brest, bspring,
            bref, bpsi, bdamage, n_bonds, dt, k_scale, kt_ratio, kr_scale, law, breakable,
            broke, f_con):
    assert kr_scale == 0.0
    return _legacy_bond_forces(x, v, w, conn, radius, active, m_el, bi, bj, bs, bt, brest,
                               bspring, n_bonds, dt, k_scale, kt_ratio, f_con), 0.0


def _network_sim() -> tuple[Simulation, BeamContact]:
    """A small bonded network: two fibres along x, three along z over them (six
    crossings, 10 pm overlaps), the x fibres' ends pulled apart at 2 m/s in x and the
    z fibres' ends pushed down, so the bonds open, shear and new contacts form."""
    mat = ElastoPlastic.elastic(su.E_PAN, poisson=su.NU, density=su.RHO_PAN)
    D = su.D
    m = Model()
    for z in (-1.6, 1.4):
        m.add_fibre(np.array([[-4.0, 0.0, z], [4.0, 0.0, z]]), D, mat, element_length=1.0)
    for x in (-2.2, 0.3, 2.6):
        m.add_fibre(np.array([[x, D - 1e-5, -4.0], [x, D - 1e-5, 4.0]]), D, mat,
                    element_length=1.0)
    nodes = [np.arange(m.fibre_nodes[f], m.fibre_nodes[f + 1]) for f in range(m.n_fibres)]
    left = np.array([nodes[0][0], nodes[1][0]])
    right = np.array([nodes[0][-1], nodes[1][-1]])
    tops = np.concatenate([[n[0], n[-1]] for n in nodes[2:]])
    contact = BeamContact(mode="bonded")
    sim = Simulation(m, CentralDifference(safety=0.8), contact=[contact],
                     constraints=[Fixed(left, name="L"),
                                  NodalMotion(right, ("x",), velocity=2.0, name="R"),
                                  NodalMotion(tops, ("y",), velocity=-1.0, name="T")],
                     failure=False, history_every=50, threads=1)
    return sim, contact


class _Forces:
    def __init__(self) -> None:
        self.f: list[np.ndarray] = []

    def maybe_record(self, sim, force: bool = False) -> None:
        self.f.append(sim.state.f_con.copy())


def test_unbreakable_bonds_reproduce_the_welds_bit_for_bit(monkeypatch):
    runs = []
    for legacy in (False, True):
        if legacy:
            monkeypatch.setattr(bc_mod, "bond_forces", _legacy)
        sim, contact = _network_sim()
        rec = _Forces()
        sim.outputs.append(rec)
        sim.run(n_steps=3000)
        runs.append((rec.f, sim.state.x.copy(), int(contact.bonds_i.size)))
    (f_new, x_new, nb_new), (f_old, x_old, nb_old) = runs
    assert nb_new == nb_old >= 6
    assert len(f_new) == len(f_old) > 3000
    assert all(np.array_equal(a, b) for a, b in zip(f_new, f_old, strict=True))
    assert np.array_equal(x_new, x_old)
    assert np.abs(f_new[-1]).max() > 0


@pytest.mark.parametrize(("gap", "bond_gap", "n"), [(0.02, 0.05, 1), (0.02, 0.0, 0),
                                                     (0.08, 0.05, 0)])
def test_initial_rule_bonds_crossings_within_the_gap(gap, bond_gap, n):
    model = su.crossed_pair(gap=gap)
    law = BondLaw(bonding="initial", bond_gap=bond_gap)
    contact = BeamContact(mode="bonded", bonds=law)
    sim = Simulation(model, CentralDifference(), contact=[contact], failure=False)
    sim.run(n_steps=5)
    assert contact.bonds_i.size == n
    if n:  # rest length: the axis distance at the start
        assert contact.bonds_rest[0] == pytest.approx(su.D + gap, abs=1e-9)


# ---------------------------------------------------------------------------- configuration
def test_junctions_section_in_config_and_template():
    cfg = CaseConfig()
    assert cfg.junctions.to_bond_law() == BondLaw()
    text = default_config_text()
    assert "[junctions]" in text and "normal_strength = inf" in text
    c2 = apply_overrides(cfg, {"contact.mode": "bonded", "junctions.normal_strength": 0.01,
                               "junctions.shear_strength": 0.02,
                               "junctions.normal_energy": 1e-3,
                               "junctions.shear_energy": 2e-3,
                               "junctions.bonding": "initial", "junctions.bond_gap": 0.05})
    opt = c2.to_tensile_options()
    assert opt.bonds.breakable and opt.bonds.bond_gap == 0.05
    for bad, field in [({"junctions.normal_strength": -1.0}, "junctions.normal_strength"),
                       ({"junctions.normal_strength": 0.01, "junctions.shear_strength": 0.01},
                        "junctions.normal_energy"),
                       ({"junctions.bond_gap": -0.1}, "junctions.bond_gap"),
                       ({"junctions.bonding": "x"}, "junctions.bonding")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            apply_overrides(cfg, bad)


MOMENT_OVERRIDES = {"junctions.moment_stiffness": 1.0, "junctions.bending_strength": 0.001,
                    "junctions.twisting_strength": 0.001, "junctions.bending_energy": 5e-5,
                    "junctions.twisting_energy": 5e-5}


@pytest.mark.slow
@pytest.mark.parametrize("moments", [False, True])
def test_run_folder_reports_junction_breaks(tmp_path, moments):
    """The pipeline with breakable bonds (pin joints, and with moment transfer):
    junction rows in breaks.csv (type column), bond counts and energy in summary.json,
    the curve's bond columns."""
    import json

    import pandas as pd

    from fibredyn.case import run_case

    cfg = apply_overrides(CaseConfig.smoke(), {
        "contact.mode": "bonded", "junctions.normal_strength": 0.003,
        "junctions.shear_strength": 0.003, "junctions.normal_energy": 1e-4,
        "junctions.shear_energy": 1e-4, "output.plots": False, "output.vtk_frames": 0,
        **(MOMENT_OVERRIDES if moments else {})})
    run_case(cfg, tmp_path / "run")
    br = pd.read_csv(tmp_path / "run" / "breaks.csv")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    curve = pd.read_csv(tmp_path / "run" / "curve.csv")
    junctions = br[br["type"] == "junction"]
    assert summary["n_bonds_formed"] >= 1
    assert summary["n_bonds_broken"] == len(junctions) >= 1
    assert summary["n_breaks"] == int((br["type"] == "fibre").sum())
    assert summary["bond_damage_work_nJ"] > 0
    assert curve["bonds_broken"].iloc[-1] == len(junctions)
    assert curve["bond_damage_work_nJ"].iloc[-1] == pytest.approx(summary["bond_damage_work_nJ"])
    assert junctions["fibre_2"].notna().all() and np.isfinite(junctions["x_um"]).all()
    assert list(br["time_us"]) == sorted(br["time_us"])


# ---------------------------------------------------------------------------- moments
MOMENT_LAW9 = np.array([0.01, 0.02, 2e-4, 6e-4, 2.0, 0.003, 0.002, 1.5e-4, 1e-4])


def _integrate4(law, k, e, lam_max, n=40000):
    """Proportional separations q = λ e (δ_n, δ_s µm; θ_b, θ_t rad) to full damage with
    stiffnesses k (4,): dissipated work Σ Δd U (nJ), the tractions at the largest load
    factor, the final damage and the energy share B."""
    d_old, work, peak, best, b = 0.0, 0.0, np.zeros(4), 0.0, 0.0
    strengths = law[[0, 1, 5, 6]]
    for lam in np.linspace(0.0, lam_max, n + 1)[1:]:
        q = lam * e
        d, b = bond_damage_moments(q[0], q[1], q[2], q[3], k[0], k[1], k[2], law)
        d = max(d_old, d)
        work += (d - d_old) * 0.5 * float(np.sum(k[[0, 1, 2, 2]] * q * q))
        d_old = d
        tr = (1 - d) * k[[0, 1, 2, 2]] * q
        r = float(np.sqrt(np.sum((tr / strengths) ** 2)))
        if r > best:
            best, peak = r, tr
        if d >= 1.0:
            break
    return work, peak, d_old, b


@pytest.mark.parametrize("e", [(0, 0, 1, 0), (0, 0, 0, 1), (1, 0, 1, 0), (0.3, 1, 0, 0.5),
                               (1, 1, 1, 1)])
def test_moment_law_pure_modes_and_mixed_rule(e):
    """Pure bending / twisting dissipate G_b / G_t at peak M_b / M_t; mixed paths start
    on the quadratic criterion and dissipate G_n + (G_mix − G_n) B^η, G_mix the
    energy-weighted mean of G_s, G_b, G_t (docs/theory.md §5.2)."""
    law = MOMENT_LAW9
    k = np.array([1.5, 0.9, 0.15])
    e = np.asarray(e, dtype=float)
    e = e / np.linalg.norm(e)
    work, peak, d, b = _integrate4(law, k, e, lam_max=0.5)
    assert d == 1.0
    u = 0.5 * k[[0, 1, 2, 2]] * e * e
    beta = u / u.sum()
    gmix = float(beta[1:] @ law[[3, 7, 8]]) / beta[1:].sum() if beta[1:].sum() else 0.0
    gc = law[2] + (gmix - law[2]) * (1 - beta[0]) ** law[4]
    assert b == pytest.approx(1 - beta[0], rel=1e-12)
    assert work == pytest.approx(gc, rel=2e-3)
    assert float(np.sum((peak / law[[0, 1, 5, 6]]) ** 2)) == pytest.approx(1.0, rel=2e-3)
    if e[0] == e[1] == e[3] == 0:
        assert work == pytest.approx(law[7], rel=2e-3) and peak[2] == pytest.approx(law[5], rel=2e-3)


@pytest.mark.parametrize(("dn", "ds"), [(0.004, 0.0), (0.008, 0.01), (0.02, 0.015), (0.0, 0.05)])
def test_moment_law_without_rotation_is_the_force_law(dn, ds):
    d4, b4 = bond_damage_moments(dn, ds, 0.0, 0.0, 1.5, 0.9, 0.15, MOMENT_LAW9)
    d2, b2 = bond_damage(dn, ds, 1.5, 0.9, MOMENT_LAW9)
    assert d4 == pytest.approx(d2, abs=1e-12) and b4 == pytest.approx(b2, abs=1e-12)


def _rotation(rv):
    out = np.empty((3, 3))
    rotvec_to_matrix(rv[0], rv[1], rv[2], out)
    return out


def _one_bond(rng, law_kr=0.5):
    """Kernel inputs of one bond between elements (0: nodes 0-1) and (1: nodes 2-3)."""
    x = np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], [0.2, 0.6, -0.5], [0.2, 0.6, 0.5]])
    R = np.stack([_rotation(rng.normal(0, 0.3, 3)) for _ in range(4)])
    conn = np.array([[0, 1], [2, 3]])
    bi, bj = np.array([0]), np.array([1])
    bs, bt = np.array([0.7]), np.array([0.5])
    ref = np.zeros((1, 3, 3))
    bond_reference(R, conn, bi, bj, bs, bt, ref)
    return x, R, conn, bi, bj, bs, bt, ref


def _call(x, v, w, R, conn, bi, bj, bs, bt, ref, spring, kr_scale, law=None):
    f = np.zeros((4, 6))
    psi = np.zeros((1, 3))
    law = MOMENT_LAW9 if law is None else law
    st, _ = bond_forces(x, v, w, R, conn, np.array([0.3, 0.3]), np.array([True, True]),
                        np.array([1e-7, 1.3e-7]), np.array([4e-9, 5e-9]), bi, bj, bs, bt,
                        np.array([0.6]), spring, ref, psi, np.zeros(1), 1, 2e-4, 0.5, 1.0,
                        kr_scale, law, False, np.zeros(1, np.int8), f)
    return f, psi, st


def test_fresh_bond_is_moment_free_and_rigid_rotations_give_none():
    rng = np.random.default_rng(3)
    x, R, conn, bi, bj, bs, bt, ref = _one_bond(rng)
    z = np.zeros((4, 3))
    f, psi, st = _call(x, z, z, R, conn, bi, bj, bs, bt, ref, np.zeros((1, 3)), 0.5)
    assert np.abs(psi).max() < 1e-14 and np.abs(f).max() < 1e-12 and st < 1e-20
    Q = _rotation([0.4, -1.1, 0.7])  # the whole pair turned rigidly
    f, psi, _ = _call(x @ Q.T, z, z, np.einsum("ij,njk->nik", Q, R), conn, bi, bj, bs, bt,
                      ref, np.zeros((1, 3)), 0.5)
    assert np.abs(psi).max() < 1e-12


def test_bond_pair_forces_and_moments_balance():
    """An opened, sheared, bent and twisted bond: Σ f = 0 and Σ (x × f + m) = 0 over
    the four nodes to round-off (the shear acts at the point dividing the axis
    distance r_i : r_j; the moments are equal and opposite)."""
    rng = np.random.default_rng(5)
    x, R, conn, bi, bj, bs, bt, ref = _one_bond(rng)
    x = x + rng.normal(0, 0.05, x.shape)
    x[2:, 1] += 0.02  # opened by 20 nm
    R = np.einsum("nij,njk->nik", np.stack([_rotation(rng.normal(0, 0.05, 3))
                                            for _ in range(4)]), R)
    v, w = rng.normal(0, 1.0, (4, 3)), rng.normal(0, 1.0, (4, 3))
    f, psi, _ = _call(x, v, w, R, conn, bi, bj, bs, bt, ref, np.array([[1e-3, 2e-3, -1e-3]]),
                      0.5)
    assert np.linalg.norm(psi) > 0.01
    scale = np.abs(f).max()
    assert np.abs(f[:, :3].sum(axis=0)).max() < 1e-13 * scale
    mom = np.cross(x, f[:, :3]).sum(axis=0) + f[:, 3:].sum(axis=0)
    assert np.abs(mom).max() < 1e-13 * scale
    # without shear: the moment k_r ψ on the second element, −k_r ψ on the first,
    # split by the shape weights
    z = np.zeros((4, 3))
    f, psi, st = _call(x, z, z, R, conn, bi, bj, bs, bt, ref, np.zeros((1, 3)), 0.5)
    kr = 0.5 * 4e-9 * 5e-9 / (9e-9 * 2e-4**2)
    m = kr * psi[0]
    assert np.allclose(f[2, 3:], (1 - bt[0]) * m, rtol=1e-12, atol=0)
    assert np.allclose(f[3, 3:], bt[0] * m, rtol=1e-12, atol=0)
    assert np.allclose(f[0, 3:], -(1 - bs[0]) * m, rtol=1e-12, atol=0)
    assert np.allclose(f[1, 3:], -bs[0] * m, rtol=1e-12, atol=0)
    assert st >= 0.5 * kr * float(psi[0] @ psi[0]) * (1 - 1e-12)


@pytest.mark.parametrize("name", ["contact_bond_bending_peak", "contact_bond_bending_energy",
                                  "contact_bond_twisting_peak", "contact_bond_twisting_energy"])
def test_bond_moment_quick(name):
    r = verify.run_case(name, quick=True)
    assert r.passed, r


@pytest.mark.slow
@pytest.mark.parametrize("name", ["contact_bond_bending_peak", "contact_bond_bending_energy",
                                  "contact_bond_twisting_peak", "contact_bond_twisting_energy",
                                  "contact_bond_mixed_onset", "contact_bond_mixed_energy"])
def test_bond_moment_independent_of_dt_and_mesh(name):
    r = verify.run_case(name, quick=False)
    assert r.passed, r
    if "mixed" not in name:
        assert len(r.details["runs"]) == 4


def test_moment_bond_checkpoint_resumes_bit_for_bit():
    ref, _, t_end = vb.bond_rotate_simulation("twisting")
    ref.run(t_end=t_end)
    sim, contact, _ = vb.bond_rotate_simulation("twisting")
    sim.run(t_end=0.4 * t_end)
    assert 0.0 < contact.bonds_damage[0] < 1.0 or np.abs(contact.bond_moments(sim.dt)).max() > 0
    arr, meta = sim.get_checkpoint()
    sim2, contact2, _ = vb.bond_rotate_simulation("twisting")
    sim2.restore_checkpoint(arr, meta)
    sim2.run(t_end=t_end)
    assert np.array_equal(sim2.state.x, ref.state.x)
    assert np.array_equal(sim2.state.R, ref.state.R)
    assert sim2.state.energy["bond_damage_work"] == ref.state.energy["bond_damage_work"]
    assert len(contact2.bond_breaks) == 1


def test_unbreakable_moment_bonds_transfer_moments_and_balance_energy():
    """Moments on, infinitely strong: the network of the weld test runs stably, the
    bonds carry moments, and the result differs from the pin joints."""
    runs = []
    for ms in (0.0, 1.0):
        sim, contact = _network_sim()
        contact.bond_law = BondLaw(moment_stiffness=ms)
        sim.run(n_steps=1500)
        runs.append((sim.state.x.copy(), contact.bond_moments(sim.dt),
                     float(sim.histories()["energy_error"][-1])))
    (x0, m0, _), (x1, m1, err1) = runs
    assert np.abs(m0).max() == 0.0 and np.abs(m1).max() > 0.0
    assert not np.array_equal(x0, x1)
    assert err1 < 0.02


def test_moment_fields_validated_and_in_template():
    text = default_config_text()
    assert "moment_stiffness = 0.0" in text and "bending_strength = inf" in text
    cfg = CaseConfig()
    c2 = apply_overrides(cfg, {"contact.mode": "bonded", "junctions.moment_stiffness": 1.0,
                               "junctions.normal_strength": 0.01,
                               "junctions.shear_strength": 0.01,
                               "junctions.normal_energy": 1e-3, "junctions.shear_energy": 1e-3,
                               "junctions.bending_strength": 0.003,
                               "junctions.twisting_strength": 0.002,
                               "junctions.bending_energy": 1e-4,
                               "junctions.twisting_energy": 1e-4})
    assert c2.to_tensile_options().bonds.moments_breakable
    for bad, field in [({"junctions.moment_stiffness": 1.5}, "junctions.moment_stiffness"),
                       ({"junctions.bending_strength": 0.003}, "junctions.bending_strength"),
                       ({"junctions.moment_stiffness": 1.0, "junctions.normal_strength": 0.01,
                         "junctions.shear_strength": 0.01, "junctions.normal_energy": 1e-3,
                         "junctions.shear_energy": 1e-3}, "junctions.bending_strength"),
                       ({"junctions.moment_stiffness": 1.0, "junctions.normal_strength": 0.01,
                         "junctions.shear_strength": 0.01, "junctions.normal_energy": 1e-3,
                         "junctions.shear_energy": 1e-3, "junctions.bending_strength": 0.003,
                         "junctions.twisting_strength": 0.002,
                         "junctions.twisting_energy": 1e-4}, "junctions.bending_energy")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            apply_overrides(cfg, bad)
    law = BondLaw(**{k: v for k, v in vb.MOMENT_LAW.items()})
    with pytest.raises(ValueError, match=r"junctions\.bending_energy = 0\.00015: must exceed"):
        law.check_stiffness(np.array([10.0]), np.array([10.0]), np.array([0.01]))
