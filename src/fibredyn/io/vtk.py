"""VTK output for ParaView: networks as ``.vtu`` line meshes and ``.pvd`` time series.

Every segment of every fibre is one VTK line cell (2 nodes); the points are the
network's points (µm). Default cell data: ``fibre_id`` and ``material`` (int64,
0-based indices). Default point data: ``diameter_um`` and ``radius_um`` (float64, µm;
every point belongs to exactly one fibre and gets that fibre's diameter and half of
it: the diameter of a segment's fibre is that of both its points, so there is no cell
``diameter`` beside it), so ParaView's *Tube* filter can draw true fibre
thickness directly: Scalars = ``radius_um``, Vary Radius = *By Absolute Scalar*
(VTK then uses the scalar itself as the radius and ignores the Radius field). See
``docs/paraview.md``.

All files are written atomically (temporary file in the same directory, then
``os.replace``).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import PurePosixPath, PureWindowsPath

import meshio
import numpy as np

from fibredyn.io.network_file import atomic_output, atomic_path
from fibredyn.network.types import Network

__all__ = ["fibre_point_data", "network_mesh", "write_network_vtu", "write_pvd"]


def _check_data(kind: str, data: Mapping[str, np.ndarray] | None, n: int,
                what: str) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if data is None:
        return out
    if not isinstance(data, Mapping):
        raise ValueError(f"{kind}: a dict name -> array is required, got {type(data).__name__}")
    for name, arr in data.items():
        if not isinstance(name, str) or not name or any(c in name for c in "<>&\"'\n"):
            raise ValueError(f"{kind}: name {name!r} is invalid; allowed: a plain non-empty string")
        a = np.asarray(arr)
        if a.dtype.kind not in "biuf":
            raise ValueError(f"{kind}[{name!r}]: dtype {a.dtype} is invalid; allowed: numbers")
        if a.ndim not in (1, 2) or a.shape[0] != n:
            raise ValueError(
                f"{kind}[{name!r}]: shape {a.shape} is invalid; allowed: ({n},) or ({n}, k), "
                f"one row per {what}"
            )
        out[name] = np.ascontiguousarray(a.astype(np.int64) if a.dtype.kind == "b" else a)
    return out


def fibre_point_data(network: Network) -> dict[str, np.ndarray]:
    """Default point data: ``diameter_um`` and ``radius_um`` (P,) float64, µm.

    Point ``i`` of fibre ``f`` (``fibre_ptr[f] <= i < fibre_ptr[f + 1]``) gets
    ``diameter[f]`` and ``diameter[f] / 2``: ParaView's Tube filter takes its radius
    only from point data (cell data cannot drive it).
    """
    ptr = np.asarray(network.fibre_ptr, dtype=np.int64)
    counts = (ptr[1:] - ptr[:-1]).astype(np.int64)
    d = np.repeat(np.asarray(network.diameter, dtype=np.float64), counts)
    return {"diameter_um": d, "radius_um": 0.5 * d}


def network_mesh(network: Network, cell_data: Mapping[str, np.ndarray] | None = None,
                 point_data: Mapping[str, np.ndarray] | None = None) -> meshio.Mesh:
    """The network as a ``meshio.Mesh`` of ``line`` cells (see the module doc).

    ``cell_data``: extra name → (E,) or (E, k) arrays, one row per segment in
    :meth:`Network.segments` order (overrides a default of the same name);
    ``point_data``: name → (P,) or (P, k) arrays (added to, or overriding, the
    default :func:`fibre_point_data`).
    """
    seg = network.segments()
    E = seg.shape[0]
    fib = network.segment_fibre()
    cd = {
        "fibre_id": fib.astype(np.int64),
        "material": network.material[fib].astype(np.int64),
    }
    cd.update(_check_data("cell_data", cell_data, E, "segment"))
    pd = fibre_point_data(network)
    pd.update(_check_data("point_data", point_data, network.n_points, "point"))
    return meshio.Mesh(
        points=np.ascontiguousarray(network.points, dtype=np.float64),
        cells=[("line", seg)],
        cell_data={k: [v] for k, v in cd.items()},
        point_data=pd,
    )


def write_network_vtu(path: str | os.PathLike, network: Network,
                      cell_data: Mapping[str, np.ndarray] | None = None,
                      point_data: Mapping[str, np.ndarray] | None = None,
                      *, binary: bool = True) -> None:
    """Write ``network`` as a VTK XML unstructured grid (``.vtu``) atomically.

    See :func:`network_mesh` for the data arrays. ``binary=False`` writes ASCII.
    """
    mesh = network_mesh(network, cell_data, point_data)
    with atomic_path(path, suffix=".vtu") as tmp:
        meshio.write(tmp, mesh, file_format="vtu", binary=binary)


def write_pvd(path: str | os.PathLike, entries: Sequence[tuple[float, str]]) -> None:
    """Write a ParaView ``.pvd`` collection of ``(time, relative .vtu filename)`` entries.

    Times must be finite (written with ``repr`` precision) and are whatever the
    caller's series is indexed by: ``fibredyn run`` writes the engineering strain
    of each frame (dimensionless, not µs; see ``fibredyn.case``), so ParaView's
    "Time" control shows the strain. File names must be
    relative paths (relative to the ``.pvd``'s directory, ``/`` separators, no
    ``..``), as ParaView resolves them from the collection's location.
    """
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for k, entry in enumerate(entries):
        try:
            t, name = entry
        except (TypeError, ValueError):
            raise ValueError(f"entries[{k}] = {entry!r} is invalid; allowed: (time, filename)") from None
        if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(t)):
            raise ValueError(f"entries[{k}] time = {t!r} is invalid; allowed: a finite number")
        if not isinstance(name, (str, os.PathLike)):
            raise ValueError(f"entries[{k}] filename = {name!r} is invalid; allowed: a string")
        s = os.fspath(name)
        pp = PurePosixPath(s.replace("\\", "/"))
        if not s or pp.is_absolute() or PureWindowsPath(s).is_absolute() or ".." in pp.parts \
                or any(ord(c) < 32 for c in s):
            raise ValueError(
                f"entries[{k}] filename = {s!r} is invalid; allowed: a relative path without '..'"
            )
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0",
                      file=pp.as_posix())
    ET.indent(root)
    text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    with atomic_output(path, "w") as fh:
        fh.write(text)
