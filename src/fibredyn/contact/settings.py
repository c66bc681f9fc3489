"""Parameter records of the contacts: the friction law and the ``[contact]`` table.

Each value is defined here once, with its default, unit and rule; the configuration
file's ``[contact]`` table *is* :class:`ContactConfig`, the procedures hand it to the
contacts (:meth:`BeamContact.from_config`, :meth:`RigidPlane.from_config`), and the
keyword arguments of those constructors are checked against the same fields.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ..schema import NonNegFloat, PosFloat, Section, UnitFloat, field_error
from ..units import J_PER_M2

__all__ = ["Friction", "ContactConfig", "ContactSettings", "CONTACT_MODES",
           "FRICTION_MOMENTS", "DEFAULT_FRICTION_MOMENTS",
           "DEFAULT_DAMPING_RATIO", "DEFAULT_TANGENTIAL_RATIO", "DEFAULT_ADHESION_RANGE",
           "MAX_ADHESION_RANGE"]

#: default fraction of critical damping of the normal contact dashpot (beam–beam and
#: rigid bodies): it acts while a contact closes and while it opens (never pulling).
#: Chosen so that sustained sliding of flexible fibres delivers Coulomb friction (the
#: capstan cases of :mod:`fibredyn.verify.friction`, issue 12)
DEFAULT_DAMPING_RATIO = 0.3
#: default ratio k_t/k_n of the tangential (stick) spring to the normal penalty
DEFAULT_TANGENTIAL_RATIO = 1.0
#: default range δ_a (µm) over which the adhesive attraction decays to 0 (10 nm: a
#: van der Waals range that stays resolved by the time steps of the pipeline);
#: used only with a work of adhesion > 0
DEFAULT_ADHESION_RANGE = 0.01
#: largest allowed adhesion range, µm (the deposition's collar covers 1 µm beyond
#: contact, the fibres are 0.6 µm thick)
MAX_ADHESION_RANGE = 0.1
#: where the fibre–fibre friction acts (in the order of the kernel's codes
#: ``_forces.FRICTION_FULL``, ``FRICTION_TORSION``, ``FRICTION_AXES``): "full" — at the contact points on the surfaces, with every moment
#: r n × F_t and every spin term ω × r in the slip; "torsion" — the same with only the
#: moments and spin about each fibre's own axis (a fibre rolls on another); "none" — at
#: the axes, forces only
FRICTION_MOMENTS = ("full", "torsion", "none")
#: the default: "full" makes the nodes' bending rotations take part in the slip, and
#: at the paper's μ = 0.7 sustained sliding then chatters and falls up to 61 % short of
#: the capstan law (docs/verification.md, "Friction moments"); "torsion" keeps the
#: rolling of fibres about their axes and holds the law within 0.9 % over R = 30 µm
#: (at half the time step and with elements as long as the diameter too)
DEFAULT_FRICTION_MOMENTS = "torsion"
#: interfibre contact modes of the test
CONTACT_MODES = ("frictional", "frictionless", "bonded", "none")


class Friction(Section):
    """Velocity-dependent Coulomb friction, seed paper eq. (1):
    μ = FD + (FS − FD)·exp(−DC·|v_rel|). FS, FD dimensionless; DC in µs/µm (= s/m,
    so LS-DYNA's value in s/m is the same number). Defaults are the paper's."""

    table = "contact"

    fs: NonNegFloat = Field(default=1.0, description="static friction coefficient FS")
    fd: NonNegFloat = Field(default=0.7, description="dynamic friction coefficient FD")
    dc: NonNegFloat = Field(default=100.0, description="exponential decay DC, µs/µm (= s/m)")

    def mu(self, speed: float) -> float:
        """The friction coefficient of eq. (1) at the sliding speed ``speed`` (µm/µs =
        m/s): FD + (FS − FD)·exp(−DC·|speed|) (the kernels compute the same law)."""
        return self.fd + (self.fs - self.fd) * math.exp(-self.dc * abs(float(speed)))

    @model_validator(mode="after")
    def _fd_below_fs(self) -> Friction:
        if self.fd > self.fs:
            raise field_error("fd", self.fd, f"must be <= fs = {self.fs:g} (the dynamic "
                              "coefficient must not exceed the static one)")
        return self


class _Mode(Section):
    """The contact mode (first key of the ``[contact]`` table)."""

    mode: Literal[CONTACT_MODES] = Field(  # type: ignore[valid-type]
        default="frictional",
        description="\"frictional\", \"frictionless\", \"bonded\" (welded crossings) or "
                    "\"none\"")


class ContactConfig(Friction, _Mode):
    """Interfibre contact of the mechanical test (the ``[contact]`` table), friction of
    seed-paper eq. (1): μ = FD + (FS − FD)·exp(−DC·|v_rel|). The friction, damping and
    adhesion also apply during deposition (whose own ``contact_mode`` and
    ``penalty_scale`` replace ``mode`` and ``penalty_scale`` there)."""

    penalty_scale: PosFloat = Field(
        default=1.0, description="factor on the default penalty stiffness")
    damping_ratio: UnitFloat = Field(
        default=DEFAULT_DAMPING_RATIO,
        description="normal contact damping, fraction of critical (0-1; closing and opening)")
    tangential_ratio: PosFloat = Field(
        default=DEFAULT_TANGENTIAL_RATIO,
        description="stick spring stiffness k_t / penalty stiffness k_n (> 0)")
    friction_moments: Literal[FRICTION_MOMENTS] = Field(  # type: ignore[valid-type]
        default=DEFAULT_FRICTION_MOMENTS,
        description="fibre-fibre friction moments: \"torsion\" (about each fibre's own "
                    "axis: fibres roll), \"full\" (every moment: chatters at mu = 0.7) or "
                    "\"none\" (the friction at the axes)")
    plane_damping_ratio: UnitFloat = Field(
        default=DEFAULT_DAMPING_RATIO,
        description="normal damping of the rigid substrate (deposition), fraction of "
                    "critical (0-1)")
    plane_tangential_ratio: PosFloat = Field(
        default=DEFAULT_TANGENTIAL_RATIO, description="k_t / k_n of the rigid substrate (> 0)")
    work_of_adhesion_J_per_m2: NonNegFloat = Field(
        default=0.0,
        description="work of adhesion W between fibres, J/m² (0 = off; deposition and test)")
    adhesion_range: Annotated[float, Field(gt=0, le=MAX_ADHESION_RANGE)] = Field(
        default=DEFAULT_ADHESION_RANGE,
        description="gap over which the adhesion falls from the pull-off force to 0, µm "
                    f"(0-{MAX_ADHESION_RANGE:g}]")

    @property
    def friction(self) -> Friction:
        """The friction law alone (:class:`Friction`)."""
        return Friction(fs=self.fs, fd=self.fd, dc=self.dc)

    @property
    def work_of_adhesion(self) -> float:
        """W in the package's units, mN/µm (= nJ/µm²; 1 J/m² = 1e-3 mN/µm)."""
        return self.work_of_adhesion_J_per_m2 * J_PER_M2

    def beam(self) -> dict[str, Any]:
        """Keyword arguments of :class:`~fibredyn.contact.beam_contact.BeamContact`
        besides mode, friction, penalty and bonds."""
        return {"damping_ratio": self.damping_ratio, "tangential_ratio": self.tangential_ratio,
                "friction_moments": self.friction_moments, "work_of_adhesion": self.work_of_adhesion,
                "adhesion_range": self.adhesion_range}

    def rigid(self) -> dict[str, float]:
        """Keyword arguments of :class:`RigidPlane` / :class:`RigidSphere` besides
        friction and penalty."""
        return {"damping_ratio": self.plane_damping_ratio,
                "tangential_ratio": self.plane_tangential_ratio}


#: the former name of the record of normal damping, tangential stiffness and adhesion
#: (now part of :class:`ContactConfig`)
ContactSettings = ContactConfig
