"""Public names of a package loaded on first use (PEP 562)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(package: str, namespace: dict[str, Any],
                 exports: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports ``exports[name]`` (a
    relative module) on first access of ``name`` and caches it in ``namespace``; other
    names are the package's submodules, imported on first access."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:  # a submodule (``import fibredyn; fibredyn.solver``)
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                msg = f"module {package!r} has no attribute {name!r}"
                raise AttributeError(msg) from None
        value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value
        return value

    return __getattr__
