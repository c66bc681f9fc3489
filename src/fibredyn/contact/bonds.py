"""The bond law of the ``bonded`` contact mode: strengths, fracture energies, the
mixed-mode exponent, the moment transfer and the bonding rule (the ``[junctions]``
section of a case).

Kernels in :mod:`._bonds`; theory in docs/theory.md §5.2. Units: mN, nJ, µm, mN·µm.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ..schema import NonNegFloat, PosFloat, Section, apply_rules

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


#: a strength: > 0, ``inf`` allowed (bonds that never break)
Strength = Annotated[float, Field(gt=0, allow_inf_nan=True)]


class BondLaw(Section):
    """The ``[junctions]`` record: cohesive law of the bonds (bilinear traction–separation per mode, quadratic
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

    table = "junctions"

    normal_strength: Strength = Field(
        default=math.inf,
        description="peak opening force of a bond, mN (inf = never breaks, welds)")
    shear_strength: Strength = Field(
        default=math.inf,
        description="peak shear force of a bond, mN (inf = never breaks; both finite or "
                    "both inf)")
    normal_energy: PosFloat | None = Field(
        default=None,
        description="fracture energy in pure opening, nJ (needed with finite strengths)",
        json_schema_extra={"example": 2e-4})
    shear_energy: PosFloat | None = Field(
        default=None,
        description="fracture energy in pure shear, nJ (needed with finite strengths)",
        json_schema_extra={"example": 3e-4})
    bk_exponent: PosFloat = Field(
        default=2.0,
        description="Benzeggagh-Kenane exponent: G_c = G_n + (G_s - G_n) B^eta (with "
                    "moments G_s is the energy-weighted mean of the shear, bending and "
                    "twisting energies)")
    bonding: Literal[BONDING_RULES] = Field(  # type: ignore[valid-type]
        default="contact",
        description="\"contact\" (weld every crossing at its first contact during the test) "
                    "or \"initial\" (only crossings within bond_gap at the test's start)")
    bond_gap: NonNegFloat = Field(
        default=0.0,
        description="crossings whose surfaces are this close at the test's start are "
                    "bonded, µm (0 = touching ones)")
    moment_stiffness: Annotated[float, Field(ge=0, le=MAX_MOMENT_STIFFNESS)] = Field(
        default=0.0,
        description="moment transfer: 0 = pin joints (bonds carry forces only, the "
                    "default); up to 1 = bonds also resist the fibres' relative rotation "
                    "with k_r = 0.5 x this x J_eff/dt^2, the rotational analogue of the "
                    "contact penalty (J_eff from the two elements' rotary inertias)",
        json_schema_extra={"example": 1.0})
    bending_strength: Strength = Field(
        default=math.inf,
        description="peak bending moment of a bond, mN·µm (about an axis normal to the "
                    "bond; needs moment_stiffness > 0; finite when the force strengths "
                    "are)")
    twisting_strength: Strength = Field(
        default=math.inf,
        description="peak twisting moment of a bond (about the line joining its two "
                    "points), mN·µm (as bending_strength)")
    bending_energy: PosFloat | None = Field(
        default=None,
        description="fracture energy in pure bending, nJ (needed with finite moment "
                    "strengths)", json_schema_extra={"example": 1.5e-4})
    twisting_energy: PosFloat | None = Field(
        default=None,
        description="fracture energy in pure twisting, nJ (needed with finite moment "
                    "strengths)", json_schema_extra={"example": 1e-4})

    @model_validator(mode="after")
    def _rules(self) -> BondLaw:
        apply_rules(self._check, BondLawError)
        return self

    def _check(self) -> None:
        """The rules between fields (each field's own range is its type)."""
        if math.isinf(self.normal_strength) != math.isinf(self.shear_strength):
            raise _bad("shear_strength" if math.isinf(self.normal_strength) else
                       "normal_strength", min(self.normal_strength, self.shear_strength),
                       "normal_strength and shear_strength must both be finite (breakable "
                       "bonds) or both inf (bonds that never break)")
        for name in ("normal_energy", "shear_energy"):
            if getattr(self, name) is None and self.breakable:
                raise _bad(name, None, "needs a fracture energy > 0 nJ when the "
                                       "strengths are finite")
        for name in ("bending_strength", "twisting_strength"):
            v = getattr(self, name)
            if self.moment_stiffness == 0.0 and math.isfinite(v):
                raise _bad(name, v, "needs moment_stiffness > 0 (without moment transfer "
                                    "the bonds carry no moments); leave it inf")
            if self.moment_stiffness > 0.0 and math.isfinite(v) != self.breakable:
                raise _bad(name, v, "must be finite when normal_strength and "
                           "shear_strength are finite and inf when they are inf "
                           f"(normal_strength = {self.normal_strength:g})")
        for name in ("bending_energy", "twisting_energy"):
            if getattr(self, name) is None and self.moments_breakable:
                raise _bad(name, None, "needs a fracture energy > 0 nJ when the moment "
                                       "strengths are finite")

    def to_bond_law(self) -> BondLaw:
        """The record itself (the configuration's ``junctions`` is this class)."""
        return self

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
