"""Network files: one ``.npz`` archive, arrays only, metadata as embedded JSON.

Layout (format ``fibredyn.network``, version :data:`FORMAT_VERSION`)
--------------------------------------------------------------------
=================  =========  ===========  =====================================
member             dtype      shape        meaning
=================  =========  ===========  =====================================
``header``         uint8      (n,)         UTF-8 JSON ``{"format": "fibredyn.network",
                                           "version": 2}``
``points_um``      float64    (P, 3)       node coordinates, µm (finite)
``fibre_ptr``      int64      (F+1,)       CSR pointer: 0 … P, ≥ 2 points per fibre
``diameter_um``    float64    (F,)         fibre diameter, µm, finite and > 0
``material``       int64      (F,)         material index ≥ 0
``cell_um``        float64    (2,)         (Lx, Lz), µm, finite and > 0
``angle_rad``      float64    (F,)         in-plane fibre angle, rad, finite
                                           (``Network.angle``; degrees = rad · 180/π)
``meta_json``      uint8      (m,)         UTF-8 JSON object (``Network.meta``)
=================  =========  ===========  =====================================

Every member with a unit has it in its name. Version 1 files (fibredyn before the
units were in the names: ``points``, ``diameter``, ``cell``, ``angle``, the same
values in the same units) are still read (:data:`MEMBER_NAMES`); files are written
as version 2.

The metadata travels inside the archive (no sidecar file), so a network is always
one file. Arrays are written with ``np.savez`` (uncompressed unless
``compress=True``) and read with ``np.load(allow_pickle=False)``; before any array
is materialised its ``.npy`` header is checked (dtype, shape, declared size against
the member's size and :data:`MAX_MEMBER_BYTES`), so truncated, corrupt or hostile
files (pickles, object arrays, oversized headers, extra members) raise
:class:`NetworkFileError` naming the file and the problem. Writes are atomic: a
temporary file in the destination directory, ``fsync``, then ``os.replace``.
The path is used exactly as given (no ``.npz`` is appended).
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import numpy.lib.format as npformat

from fibredyn._files import atomic_output, atomic_path
from fibredyn.network.types import Network

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "MEMBER_NAMES", "NetworkFileError", "save_network",
           "load_network", "atomic_output", "atomic_path", "NETWORK_JSON_NAMES",
           "network_json_record", "read_network_json"]

FORMAT_NAME = "fibredyn.network"
FORMAT_VERSION = 2
#: largest uncompressed member accepted by :func:`load_network` (bytes)
MAX_MEMBER_BYTES = 4 * 1024**3
_MAX_JSON_BYTES = 64 * 1024**2

_SPEC: dict[str, tuple[str, int]] = {  # array (Network's name) -> (dtype kind, ndim)
    "header": ("u", 1),
    "points": ("f", 2),
    "fibre_ptr": ("i", 1),
    "diameter": ("f", 1),
    "material": ("i", 1),
    "cell": ("f", 1),
    "angle": ("f", 1),
    "meta_json": ("u", 1),
}
_ITEMSIZE = {"header": 1, "meta_json": 1}
#: format version → array (``Network``'s attribute) → its member name in the file;
#: version 2 names carry the unit (µm, rad), version 1 (read only) had none
MEMBER_NAMES: dict[int, dict[str, str]] = {
    1: {k: k for k in _SPEC},
    2: {"header": "header", "points": "points_um", "fibre_ptr": "fibre_ptr",
        "diameter": "diameter_um", "material": "material", "cell": "cell_um",
        "angle": "angle_rad", "meta_json": "meta_json"},
}


class NetworkFileError(ValueError):
    """A network file is missing, unreadable, corrupt, truncated or not of this format."""

    def __init__(self, path: str | os.PathLike, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"network file {self.path!r}: {problem}")


# ----------------------------------------------------------------------------- save
def _json_bytes(obj: Any, what: str) -> np.ndarray:
    try:
        text = json.dumps(obj, allow_nan=False, sort_keys=True, ensure_ascii=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what}: not JSON-serialisable ({exc})") from None
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8).copy()


def save_network(path: str | os.PathLike, network: Network, *, compress: bool = False) -> None:
    """Write ``network`` to ``path`` atomically (format described in the module doc).

    The network is checked first (same rules as :func:`load_network`); an invalid
    network or non-JSON metadata raises ``ValueError`` (naming the ``Network``'s
    attribute) and nothing is written. Members are named as in version
    :data:`FORMAT_VERSION` (:data:`MEMBER_NAMES`: ``points_um``, ``diameter_um``, ...).
    """
    arrays = {
        "points": np.ascontiguousarray(network.points, dtype=np.float64),
        "fibre_ptr": np.ascontiguousarray(network.fibre_ptr, dtype=np.int64),
        "diameter": np.ascontiguousarray(network.diameter, dtype=np.float64),
        "material": np.ascontiguousarray(network.material, dtype=np.int64),
        "cell": np.ascontiguousarray(network.cell, dtype=np.float64),
        "angle": np.ascontiguousarray(network.angle, dtype=np.float64),
    }
    problem = _check_consistency(arrays)
    if problem:
        raise ValueError(f"network: {problem}")
    if not isinstance(network.meta, dict):
        raise ValueError(f"network.meta: a dict is required, got {type(network.meta).__name__}")
    arrays["meta_json"] = _json_bytes(network.meta, "network.meta")
    arrays["header"] = _json_bytes({"format": FORMAT_NAME, "version": FORMAT_VERSION}, "header")
    names = MEMBER_NAMES[FORMAT_VERSION]
    members = {names[k]: v for k, v in arrays.items()}
    writer = np.savez_compressed if compress else np.savez
    with atomic_output(path, "wb") as fh:
        # allow_pickle given explicitly (numpy's default) so the ** unpacking of the
        # array dict is not matched against it by the type checker
        writer(fh, allow_pickle=True, **members)


# ----------------------------------------------------------------------------- load
def _check_consistency(a: dict[str, np.ndarray],
                       names: dict[str, str] | None = None) -> str | None:
    """First problem found in the core arrays (keys: ``Network``'s attributes), or
    None; ``names``: how the problem names each array (a file's member names)."""
    n = names or MEMBER_NAMES[1]
    pts, ptr = a["points"], a["fibre_ptr"]
    if pts.ndim != 2 or pts.shape[1] != 3:
        return f"{n['points']} has shape {pts.shape}; expected (P, 3)"
    if ptr.ndim != 1 or ptr.shape[0] < 1:
        return f"{n['fibre_ptr']} has shape {ptr.shape}; expected (F+1,) with F >= 0"
    F = ptr.shape[0] - 1
    for name in ("diameter", "material", "angle"):
        if a[name].shape != (F,):
            return f"{n[name]} has shape {a[name].shape}; expected ({F},) (one per fibre)"
    if a["cell"].shape != (2,):
        return f"{n['cell']} has shape {a['cell'].shape}; expected (2,)"
    if ptr[0] != 0:
        return f"{n['fibre_ptr']}[0] = {int(ptr[0])}; expected 0"
    if ptr[-1] != pts.shape[0]:
        return f"{n['fibre_ptr']}[-1] = {int(ptr[-1])}; expected P = {pts.shape[0]}"
    if F and (np.diff(ptr) < 2).any():
        f = int(np.flatnonzero(np.diff(ptr) < 2)[0])
        return (f"fibre {f} has {int(ptr[f + 1] - ptr[f])} points; expected >= 2 "
                f"({n['fibre_ptr']} monotone)")
    if not np.isfinite(pts).all():
        return f"{n['points']} contains non-finite coordinates (µm)"
    d = a["diameter"]
    if not (np.isfinite(d).all() and (d > 0).all()):
        return f"{n['diameter']} must be finite and > 0 µm"
    if (a["material"] < 0).any():
        return f"{n['material']} indices must be >= 0"
    c = a["cell"]
    if not (np.isfinite(c).all() and (c > 0).all()):
        return f"{n['cell']} = {c.tolist()} must be finite and > 0 µm"
    if not np.isfinite(a["angle"]).all():
        return f"{n['angle']} must be finite (rad)"
    return None


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, key: str,
                 path: str | os.PathLike, name: str | None = None) -> np.ndarray:
    """Array ``key`` (see :data:`_SPEC`) of member ``info``, whose name in the file is
    ``name`` (default ``key``), checked before it is read."""
    kind, ndim = _SPEC[key]
    name = name or key
    try:
        with zf.open(info) as fh:
            version = npformat.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = npformat.read_array_header_1_0(fh)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = npformat.read_array_header_2_0(fh)
            else:  # pragma: no cover - read_magic accepts only these
                raise NetworkFileError(path, f"member {name!r}: unsupported .npy version {version}")
            header_len = fh.tell() if fh.seekable() else None
    except NetworkFileError:
        raise
    except Exception as exc:  # any parse failure means a corrupt member
        raise NetworkFileError(path, f"member {name!r}: not a valid .npy array ({exc})") from None
    if dtype.hasobject or dtype.kind != kind or dtype.fields is not None or dtype.subdtype:
        raise NetworkFileError(
            path, f"member {name!r}: dtype {dtype} is invalid; expected "
            f"{ {'f': 'float64', 'i': 'int64', 'u': 'uint8'}[kind] }"
        )
    want_size = _ITEMSIZE.get(key, 8)
    if dtype.itemsize != want_size:
        raise NetworkFileError(path, f"member {name!r}: dtype {dtype} has itemsize "
                               f"{dtype.itemsize}; expected {want_size}")
    if len(shape) != ndim:
        raise NetworkFileError(path, f"member {name!r}: shape {shape} has {len(shape)} "
                               f"dimensions; expected {ndim}")
    nbytes = math.prod(shape) * dtype.itemsize
    limit = _MAX_JSON_BYTES if key in ("header", "meta_json") else MAX_MEMBER_BYTES
    if nbytes > limit:
        raise NetworkFileError(path, f"member {name!r}: declares {nbytes} bytes; limit {limit}")
    expected = nbytes + (header_len or 0)
    if header_len is not None and info.file_size != expected:
        raise NetworkFileError(
            path, f"member {name!r}: holds {info.file_size} bytes but its header declares "
            f"{expected} (truncated or corrupt)"
        )
    try:
        with zf.open(info) as fh:
            arr = npformat.read_array(fh, allow_pickle=False)
    except Exception as exc:  # CRC errors, short reads, ...
        raise NetworkFileError(path, f"member {name!r}: cannot be read ({exc})") from None
    if arr.shape != tuple(shape):  # pragma: no cover - defensive
        raise NetworkFileError(path, f"member {name!r}: read shape {arr.shape} != {shape}")
    return np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("="))


def _decode_json(raw: np.ndarray, name: str, path: str | os.PathLike) -> Any:
    try:
        return json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise NetworkFileError(path, f"member {name!r}: invalid UTF-8 JSON ({exc})") from None


def load_network(path: str | os.PathLike) -> Network:
    """Read a network written by :func:`save_network`, of this format version or an
    earlier one (version 1: the members without units in their names).

    Raises :class:`NetworkFileError` (a ``ValueError``) naming the file and the
    problem when the file is missing, unreadable, not a zip/npz archive, holds
    missing/extra/pickled/object members, wrong dtypes or shapes, truncated data,
    inconsistent arrays (``fibre_ptr`` not 0…P or a fibre with < 2 points,
    non-finite coordinates, non-positive diameters or cell, negative materials),
    a foreign format or a newer version, or metadata that is not a JSON object.
    """
    p = Path(path)
    if not p.is_file():
        raise NetworkFileError(path, "does not exist or is not a regular file")
    try:
        zf = zipfile.ZipFile(p, "r")
    except zipfile.BadZipFile:
        raise NetworkFileError(path, "not an .npz (zip) archive (corrupt, truncated or "
                               "another kind of file)") from None
    except NotImplementedError as exc:  # a (damaged) header asks for an unknown zip feature
        raise NetworkFileError(path, f"not an .npz archive this reader supports ({exc}; "
                               "corrupt, or written by another program)") from None
    except OSError as exc:
        raise NetworkFileError(path, f"cannot be opened ({exc})") from None
    with zf:
        current = sorted(n + ".npy" for n in MEMBER_NAMES[FORMAT_VERSION].values())
        known = {n for names in MEMBER_NAMES.values() for n in names.values()}
        infos: dict[str, zipfile.ZipInfo] = {}
        for info in zf.infolist():
            name = info.filename
            if not name.endswith(".npy"):
                raise NetworkFileError(path, f"unexpected archive member {name!r}")
            member = name[:-4]
            if member not in known:
                raise NetworkFileError(path, f"unexpected archive member {name!r}; expected "
                                       f"{current}")
            if member in infos:
                raise NetworkFileError(path, f"duplicate archive member {name!r}")
            infos[member] = info
        if "header" not in infos:
            raise NetworkFileError(path, f"missing members {['header']}")
        header = _decode_json(_read_member(zf, infos["header"], "header", path), "header", path)
        if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
            raise NetworkFileError(path, f"header {header!r} is not a {FORMAT_NAME!r} header")
        version = header.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise NetworkFileError(path, f"header version {version!r} is invalid")
        if version > FORMAT_VERSION:
            raise NetworkFileError(path, f"format version {version} is newer than the supported "
                                   f"{FORMAT_VERSION}; upgrade fibredyn")
        names = MEMBER_NAMES[version]
        wrong = sorted(set(infos) - set(names.values()))
        if wrong:
            raise NetworkFileError(
                path, f"unexpected archive member {wrong[0] + '.npy'!r} in a version {version} "
                f"file; expected {sorted(n + '.npy' for n in names.values())}")
        missing = sorted(set(names.values()) - set(infos))
        if missing:
            raise NetworkFileError(path, f"missing members {missing}")
        arrays = {k: _read_member(zf, infos[names[k]], k, path, names[k])
                  for k in _SPEC if k not in ("header", "meta_json")}
        meta = _decode_json(_read_member(zf, infos["meta_json"], "meta_json", path),
                            "meta_json", path)
    if not isinstance(meta, dict):
        raise NetworkFileError(path, f"meta_json holds a {type(meta).__name__}; expected an object")
    problem = _check_consistency(arrays, names)
    if problem:
        raise NetworkFileError(path, problem)
    return Network(
        points=arrays["points"].astype(np.float64, copy=False),
        fibre_ptr=arrays["fibre_ptr"].astype(np.int64, copy=False),
        diameter=arrays["diameter"].astype(np.float64, copy=False),
        material=arrays["material"].astype(np.int64, copy=False),
        cell=arrays["cell"].astype(np.float64, copy=False),
        angle=arrays["angle"].astype(np.float64, copy=False),
        meta=meta,
    )


# ----------------------------------------------------------------------------- network.json
#: :func:`~fibredyn.network.stats.network_stats` key → its name in ``network.json``
#: (the unit in the name; see docs/outputs.md). Keys not listed keep their name
#: (counts, dimensionless ratios). ``fibre_density`` is the fibre *material* density,
#: µg/µm³ in the statistics, written in kg/m³ (1.18e-6 µg/µm³ = 1180 kg/m³).
NETWORK_JSON_NAMES: dict[str, str] = {
    "fibre_length_mean": "fibre_length_mean_um",
    "fibre_length_std": "fibre_length_std_um",
    "fibre_length_total": "fibre_length_total_um",
    "cell_area": "cell_area_um2",
    "length_density": "length_density_um_per_um2",
    "fibre_density": "material_density_kg_per_m3",
    "basis_weight": "basis_weight_g_per_m2",
    "diameter_mean": "diameter_mean_um",
    "diameter_std": "diameter_std_um",
    "raster_resolution": "raster_resolution_um",
    "y_min": "y_min_um",
    "y_max": "y_max_um",
    "thickness": "thickness_um",
    "n_contact_pairs": "n_fibre_pairs_in_contact",
}
#: value factors of renamed keys whose unit changes (µg/µm³ → kg/m³)
_NETWORK_JSON_FACTORS = {"fibre_density": 1.0e9}


def network_json_record(stats: dict[str, Any]) -> dict[str, Any]:
    """The statistics as written to ``network.json``: keys renamed by
    :data:`NETWORK_JSON_NAMES` (units in the names), the order kept; keys already
    in the file's naming pass through unchanged."""
    out: dict[str, Any] = {}
    for k, v in stats.items():
        new = NETWORK_JSON_NAMES.get(k, k)
        f = _NETWORK_JSON_FACTORS.get(k)
        out[new] = v * f if f is not None and isinstance(v, (int, float)) \
            and not isinstance(v, bool) else v
    return out


def read_network_json(path: str | os.PathLike) -> dict[str, Any]:
    """Read a ``network.json``, of this version or an earlier one (whose keys had no
    units: ``basis_weight``, ``fibre_density`` in µg/µm³, ...), with the current names.

    Raises :class:`NetworkFileError` when it is missing, not JSON or not an object."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise NetworkFileError(path, f"cannot be read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise NetworkFileError(path, f"is not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise NetworkFileError(path, f"holds a {type(data).__name__}; expected an object")
    return network_json_record(data)
