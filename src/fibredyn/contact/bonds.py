"""The bond law of the ``bonded`` contact mode: strengths, fracture energies, the
mixed-mode exponent, the moment transfer and the bonding rule (the ``[junctions]``
section of a case).

Kernels in :mod:`._bonds`; theory in docs/theory.md §5.2. Units: mN, nJ, µm, mN·µm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: bonding rules: "contact" welds every element pair at its first contact (the
#: deposited crossings at the test's first step and any contact made later; today's
#: rule), "initial" only the pairs within ``bond_gap`` at the test's first step
BONDING_RULES = ("contact", "initial")
#: largest moment_stiffness: the rotational penalty is then the rotational analogue of
#: the translational one at penalty_scale = 1 (stable at the pipeline's time steps)
MAX_MOMENT_STIFFNESS = 1.0


class BondLawError(ValueError):
    """A bad bond-law parameter: ``field`` (name in ``[junctions]``), ``value``,
    ``allowed``."""

    def __init__(self, field: str, value, allowed: str) -> None:
        super().__init__(f"junctions.{field} = {value!r}: {allowed}")
        self.field, self.value, self.allowed = field, value, allowed


def _bad(name: str, value, allowed: str) -> BondLawError:
    return BondLawError(name, value, allowed)


@dataclass
class BondLaw:
    """Cohesive law of the bonds (bilinear traction–separation per mode, quadratic
    initiation, Benzeggagh–Kenane propagation; Camanho & Dávila 2002).

    normal_strength, shear_strength : peak normal (opening) and shear force of a bond,
        mN; ``inf`` (default): bonds never break (welds, the mode's behaviour before
        breakable bonds). Both finite or both infinite.
    normal_energy, shear_energy : fracture energies G_n, G_s of a bond, nJ (the work
        that separates it completely in pure opening / pure shear); required when the
        strengths are finite.
    bk_exponent : η of the Benzeggagh–Kenane criterion G_c = G_n + (G_s − G_n)·B^η
        (B the shear share of the energy), > 0; default 2.
    bonding : "contact" (default: every element pair is bonded at its first contact,
        during the whole test; a pair whose bond broke, and the pairs next to it, are
        never bonded again) or "initial" (only the pairs within ``bond_gap`` of each
        other at the test's first step, i.e. after deposition; later contacts are
        frictional).
    bond_gap : "initial" rule: crossings whose surfaces are at most this far apart at
        the first step are bonded, µm (>= 0; 0 = the touching ones); with "contact"
        it adds the crossings within the gap at the first step.
    moment_stiffness : moment transfer. 0 (default): pin joints, the bonds carry forces
        only (the behaviour before moment transfer; every published number of the
        package). In (0, MAX_MOMENT_STIFFNESS]: the bonds also resist the relative
        rotation ψ of the two fibres with the moment k_r ψ, k_r = 0.5·moment_stiffness·
        J_i J_j/(J_i + J_j)/dt² (mN·µm/rad; J the half-element rotary inertias), the
        rotational analogue of the contact penalty (docs/theory.md §5.2).
    bending_strength, twisting_strength : peak bending moment (about an axis normal to
        the line joining the bond points) and twisting moment (about that line) of a
        bond, mN·µm; with moment_stiffness > 0 finite when the force strengths are
        finite (and inf when they are); inf without moment transfer.
    bending_energy, twisting_energy : fracture energies G_b, G_t in pure bending /
        pure twisting, nJ; required when the moment strengths are finite.
    """

    normal_strength: float = math.inf
    shear_strength: float = math.inf
    normal_energy: float | None = None
    shear_energy: float | None = None
    bk_exponent: float = 2.0
    bonding: str = "contact"
    bond_gap: float = 0.0
    moment_stiffness: float = 0.0
    bending_strength: float = math.inf
    twisting_strength: float = math.inf
    bending_energy: float | None = None
    twisting_energy: float | None = None

    def __post_init__(self) -> None:
        for name in ("normal_strength", "shear_strength"):
            v = float(getattr(self, name))
            if not (v > 0):  # also NaN
                raise _bad(name, getattr(self, name), "must be > 0 mN (inf: never breaks)")
            setattr(self, name, v)
        if math.isinf(self.normal_strength) != math.isinf(self.shear_strength):
            raise _bad("shear_strength" if math.isinf(self.normal_strength) else
                       "normal_strength", min(self.normal_strength, self.shear_strength),
                       "normal_strength and shear_strength must both be finite (breakable "
                       "bonds) or both inf (bonds that never break)")
        for name in ("normal_energy", "shear_energy"):
            v = getattr(self, name)
            if v is None:
                if self.breakable:
                    raise _bad(name, None, "needs a fracture energy > 0 nJ when the "
                                             "strengths are finite")
                continue
            if not (math.isfinite(float(v)) and float(v) > 0):
                raise _bad(name, v, "must be a finite number > 0 nJ")
            setattr(self, name, float(v))
        if not (math.isfinite(float(self.bk_exponent)) and self.bk_exponent > 0):
            raise _bad("bk_exponent", self.bk_exponent, "must be a finite number > 0")
        self.bk_exponent = float(self.bk_exponent)
        if self.bonding not in BONDING_RULES:
            raise _bad("bonding", self.bonding, f"allowed {list(BONDING_RULES)}")
        if not (math.isfinite(float(self.bond_gap)) and self.bond_gap >= 0):
            raise _bad("bond_gap", self.bond_gap, "must be a finite number >= 0 µm")
        self.bond_gap = float(self.bond_gap)
        self._check_moments()

    def _check_moments(self) -> None:
        ms = self.moment_stiffness
        if not (math.isfinite(float(ms)) and 0.0 <= float(ms) <= MAX_MOMENT_STIFFNESS):
            raise _bad("moment_stiffness", ms, f"must be a number in [0, "
                       f"{MAX_MOMENT_STIFFNESS:g}] (0 = pin joints, no moment transfer)")
        self.moment_stiffness = float(ms)
        for name in ("bending_strength", "twisting_strength"):
            v = float(getattr(self, name))
            if not (v > 0):
                raise _bad(name, getattr(self, name), "must be > 0 mN·µm (inf: never breaks)")
            setattr(self, name, v)
            if self.moment_stiffness == 0.0 and math.isfinite(v):
                raise _bad(name, v, "needs moment_stiffness > 0 (without moment transfer "
                                    "the bonds carry no moments); leave it inf")
            if self.moment_stiffness > 0.0 and math.isfinite(v) != self.breakable:
                raise _bad(name, v, "must be finite when normal_strength and "
                           "shear_strength are finite and inf when they are inf "
                           f"(normal_strength = {self.normal_strength:g})")
        for name in ("bending_energy", "twisting_energy"):
            v = getattr(self, name)
            if v is None:
                if self.moments_breakable:
                    raise _bad(name, None, "needs a fracture energy > 0 nJ when the moment "
                                             "strengths are finite")
                continue
            if not (math.isfinite(float(v)) and float(v) > 0):
                raise _bad(name, v, "must be a finite number > 0 nJ")
            setattr(self, name, float(v))

    @property
    def breakable(self) -> bool:
        """True when the bonds have finite strengths."""
        return math.isfinite(self.normal_strength)

    @property
    def moments_breakable(self) -> bool:
        """True when the bonds carry moments with finite strengths."""
        return self.moment_stiffness > 0.0 and math.isfinite(self.bending_strength)

    def law(self) -> np.ndarray:
        """(9,) ``[N, S, G_n, G_s, η, M_b, M_t, G_b, G_t]`` for the kernel (energies inf
        when unbreakable)."""
        gn = self.normal_energy if self.breakable else math.inf
        gs = self.shear_energy if self.breakable else math.inf
        gb = self.bending_energy if self.moments_breakable else math.inf
        gt = self.twisting_energy if self.moments_breakable else math.inf
        return np.array([self.normal_strength, self.shear_strength, gn, gs,
                         self.bk_exponent, self.bending_strength, self.twisting_strength,
                         gb, gt], dtype=np.float64)

    def check_stiffness(self, kn: np.ndarray, kt: np.ndarray,
                        kr: np.ndarray | None = None) -> None:
        """Raise when the softening cannot be represented: the critical separation
        2G/F must exceed the elastic separation F/k at the strength for the smallest
        stiffness k (mN/µm) of the new bonds (the normal penalty k and the tangential
        k_t; with moments the rotational k_r, mN·µm/rad, against M²/(2k_r)), i.e.
        G > F²/(2k)."""
        if not self.breakable or kn.size == 0:
            return
        modes = [("normal", self.normal_strength, self.normal_energy, kn),
                 ("shear", self.shear_strength, self.shear_energy, kt)]
        if self.moments_breakable and kr is not None:
            modes += [("bending", self.bending_strength, self.bending_energy, kr),
                      ("twisting", self.twisting_strength, self.twisting_energy, kr)]
        for name, f, g, k in modes:
            unit = "mN·µm/rad" if name in ("bending", "twisting") else "mN/µm"
            kmin = float(np.min(k))
            need = f * f / (2.0 * kmin)
            if g is not None and not g > need:
                raise _bad(f"{name}_energy", g,
                           f"must exceed {name}_strength²/(2k) = {need:.3g} nJ, the elastic "
                           f"energy of a bond at its strength with the contact stiffness "
                           f"k = {kmin:.3g} {unit} (else it would break without softening); "
                           f"raise it or lower {name}_strength")
