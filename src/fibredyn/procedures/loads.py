"""The loads of the mechanical test as small frame strategies (``test.load``).

A load says how the rigid frame is cut into parts, which parts stay fixed, which move,
along which in-plane unit vector and over which gauge length (µm):

* :class:`Tension` (the paper's, §2 Fig. 4): the frame cut across the test direction
  ``d`` at the cell's centre; the left half fixed, the right half moved along ``d``.
* :class:`Shear`: the same halves, the right half moved across, along ``t`` (simple
  shear of the frame).
* :class:`Biaxial`: the frame cut into its four sides; left and bottom fixed, right
  moved along ``d`` and top along ``t`` (each at the same strain rate).

:func:`tensile_test <fibredyn.procedures.tensile.tensile_test>` asks the load for its
:class:`Layout` and has no branch on the load's name. A new load is a new class here
and a name in :data:`LOADS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Model
from .frame import Frame, split_halves, split_sides

__all__ = ["Layout", "Tension", "Shear", "Biaxial", "LOADS", "load_named"]


@dataclass
class Layout:
    """The frame parts of one test.

    sides : frame part name → (n,) end nodes tied to it.
    movers : moving part name → (3,) unit vector of its motion (the first is the main
        one: the curve's strain and force are measured on it).
    lengths : moving part name → gauge length along its motion, µm.
    fixed : names of the fixed parts.
    extra : curve columns of further moving parts: (strain column, force column,
        part name), e.g. ``("strain_z", "force_z_mN", "top")``.
    """

    sides: dict[str, np.ndarray]
    movers: dict[str, np.ndarray]
    lengths: dict[str, float]
    fixed: list[str]
    extra: list[tuple[str, str, str]] = field(default_factory=list)

    @property
    def main(self) -> str:
        """The moving part the curve is measured on."""
        return next(iter(self.movers))

    def halves(self) -> tuple[np.ndarray, np.ndarray]:
        """(fixed, moving) end nodes, all parts of each kind together."""
        fixed = np.concatenate([self.sides[n] for n in self.fixed])
        moving = np.concatenate([self.sides[n] for n in self.movers])
        return fixed, moving


class Tension:
    """The paper's test: halves, the right one pulled along the test direction."""

    name = "tension"

    def layout(self, model: Model, x: np.ndarray, frame: Frame, direction, origin) -> Layout:
        left, right = split_halves(model, x, frame.cell, direction, origin)
        return Layout({"left": left, "right": right}, {"right": self.motion(frame)},
                      {"right": frame.length}, ["left"])

    def motion(self, frame: Frame) -> np.ndarray:
        return frame.d


class Shear(Tension):
    """Halves, the right one moved across the test direction (simple shear)."""

    name = "shear"

    def motion(self, frame: Frame) -> np.ndarray:
        return frame.t


class Biaxial:
    """Four sides: right pulled along the test direction, top across it."""

    name = "biaxial"

    def layout(self, model: Model, x: np.ndarray, frame: Frame, direction, origin) -> Layout:
        sides = split_sides(model, x, frame.cell, direction, origin)
        return Layout(sides, {"right": frame.d, "top": frame.t},
                      {"right": frame.length, "top": frame.width}, ["left", "bottom"],
                      [("strain_z", "force_z_mN", "top")])


#: the loads by their ``test.load`` names
LOADS = {cls.name: cls() for cls in (Tension, Shear, Biaxial)}


def load_named(name: str) -> Tension | Biaxial:
    """The load called ``name`` (``test.load``)."""
    try:
        return LOADS[name]
    except KeyError:
        raise ValueError(f"test.load = {name!r}: allowed {list(LOADS)}") from None
