"""fibredyn: explicit-dynamics 3D finite-element simulation of nanofibre networks.

Units everywhere: µm, µs, µg, so force in mN, stress in GPa, energy in nJ
(see :mod:`fibredyn.units`).

The public API is re-exported here (loaded on first use, so that ``import fibredyn``
and a study's worker processes start quickly); submodules hold one concept each::

    from fibredyn import Model, ElastoPlastic, Simulation, CentralDifference, Fixed
    from fibredyn import CaseConfig, run_case
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _omp_env  # noqa: F401 - first: sets OMP_WAIT_POLICY before Numba's pool starts
from ._kernel_cache import refresh as _refresh_kernel_cache
from ._lazy import lazy_exports

# before any kernel module loads: a kernel whose callees' sources changed must not be
# loaded from Numba's cache (see fibredyn._kernel_cache)
_refresh_kernel_cache()

__version__ = "0.1.0"

#: public name → the module that defines it
_EXPORTS = {
    "Fixed": ".bc", "NodalMotion": ".bc", "PointLoad": ".bc", "RigidBody": ".bc",
    "BeamContact": ".contact.beam_contact", "RigidPlane": ".contact.beam_contact",
    "RigidSphere": ".contact.beam_contact", "Friction": ".contact.settings",
    "ContactConfig": ".contact.settings", "CircularSection": ".elements.section",
    "ConfigError": ".errors", "FibredynError": ".errors", "InstabilityError": ".errors",
    "ElastoPlastic": ".materials", "pan_table1": ".materials", "Model": ".model",
    "generate_network": ".network.generate", "Network": ".network.types",
    "DepositionOptions": ".procedures.deposit", "deposit": ".procedures.deposit",
    "TensileOptions": ".procedures.tensile", "tensile_test": ".procedures.tensile",
    "CentralDifference": ".solver", "MassOptions": ".solver", "Simulation": ".solver",
    "State": ".solver", "CaseConfig": ".config", "load_config": ".config",
    "run_case": ".case",
}

__all__ = [
    "BeamContact",
    "CaseConfig",
    "CentralDifference",
    "CircularSection",
    "ConfigError",
    "ContactConfig",
    "DepositionOptions",
    "ElastoPlastic",
    "FibredynError",
    "Fixed",
    "Friction",
    "InstabilityError",
    "MassOptions",
    "Model",
    "Network",
    "NodalMotion",
    "PointLoad",
    "RigidBody",
    "RigidPlane",
    "RigidSphere",
    "Simulation",
    "State",
    "TensileOptions",
    "__version__",
    "deposit",
    "generate_network",
    "load_config",
    "pan_table1",
    "run_case",
    "tensile_test",
]


__getattr__ = lazy_exports(__name__, globals(), _EXPORTS)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # the names as type checkers see them
    from .bc import Fixed, NodalMotion, PointLoad, RigidBody
    from .case import run_case
    from .config import CaseConfig, load_config
    from .contact.beam_contact import BeamContact, RigidPlane, RigidSphere
    from .contact.settings import ContactConfig, Friction
    from .elements.section import CircularSection
    from .errors import ConfigError, FibredynError, InstabilityError
    from .materials import ElastoPlastic, pan_table1
    from .model import Model
    from .network.generate import generate_network
    from .network.types import Network
    from .procedures.deposit import DepositionOptions, deposit
    from .procedures.tensile import TensileOptions, tensile_test
    from .solver import CentralDifference, MassOptions, Simulation, State
