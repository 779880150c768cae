"""Table files: one ``.npz`` (numpy's zip of ``.npy`` arrays, read with ``allow_pickle=False``).

Layout (format ``fistool-fis-tables``, version 1):

* ``meta``: a JSON string: ``format``, ``version``, ``robot``, ``fingerprint`` (hash of the URDF
  and override), ``params`` (resolved :class:`FISParams`), ``legs``, ``packages`` (versions of
  fistool, pinocchio, pycddlib, numpy), ``created`` and ``seconds``.
* one array per :class:`FISTables` field: ``x``, ``spacing_m``, ``singular``, ``cap_active``,
  ``ffs_vertices``, ``ffs_count``, ``volume``, ``volume_pos``, ``volume_neg``, ``mixed``,
  ``normals``, ``support`` (shapes and units in :class:`FISTables`).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from fistool.errors import OutputFileError, TableFileError
from fistool.files import atomic_path, make_folder
from fistool.fis.tables import FISParams, FISTables

FORMAT, VERSION = "fistool-fis-tables", 1
_ARRAYS = [
    f.name
    for f in fields(FISTables)
    if f.name not in ("robot", "fingerprint", "params", "legs", "meta")
]


# The provenance fields and their JSON types (``legs`` a list of names, ``packages`` names to
# versions); ``params`` is checked by FISParams itself.
_META_TYPES: dict[str, type] = {
    "robot": str,
    "fingerprint": str,
    "params": dict,
    "legs": list,
    "packages": dict,
    "created": str,
}


def _items(value: object, key: str) -> list[object]:
    """The values that must be strings: leg names, package versions (params are checked apart)."""
    if key == "params":
        return []
    if isinstance(value, dict):
        return list(value.values())
    return list(value) if isinstance(value, list) else []


def package_versions() -> dict[str, str]:
    """Versions of the packages a table file is computed with (fistool, pin, cdd, numpy)."""
    out = {}
    for dist in ("fistool", "pin", "pycddlib-standalone", "numpy"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def table_path(path: str | Path) -> Path:
    """The path a table file is written to (``.npz`` appended if missing)."""
    p = Path(path)
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


def check_writable(path: str | Path) -> Path:
    """Fail now, not after a long computation, if the table file cannot be written."""
    p = table_path(path)
    try:
        make_folder(p.parent, p)
    except OutputFileError as err:
        raise TableFileError(str(p), f"cannot write: {err.reason}") from err
    for q in {Path(path), p}:  # `--out /dev/full` must not become /dev/full.npz
        if q.exists() and not q.is_file():
            raise TableFileError(
                str(q), "not a regular file (a folder, device or pipe); choose another --out"
            )
    if not os.access(p if p.exists() else p.parent, os.W_OK):
        raise TableFileError(str(p), "cannot write there; choose another --out")
    return p


def save_tables(tables: FISTables, path: str | Path) -> Path:
    """Write tables to ``path`` (``.npz`` appended if missing); returns the path written."""
    p = table_path(path)
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "robot": tables.robot,
        "fingerprint": tables.fingerprint,
        "params": asdict(tables.params),
        "legs": list(tables.legs),
        "packages": package_versions(),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "seconds": tables.meta.get("seconds"),
    }
    try:
        with atomic_path(check_writable(p)) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, meta=np.array(json.dumps(meta)), **{k: getattr(tables, k) for k in _ARRAYS}
            )
    except OSError as err:
        raise TableFileError(
            str(p), f"cannot write: {err.strerror}; nothing was written, choose another --out"
        ) from err
    return p


def load_tables(
    path: str | Path,
    *,
    robot: str | None = None,
    fingerprint: str | None = None,
    params: FISParams | None = None,
) -> FISTables:
    """Read tables written by :func:`save_tables`, without recomputing anything.

    Args:
        path: the ``.npz`` file.
        robot, fingerprint, params: when given, the file must have been made for this robot
            (name, URDF/override hash) and these resolved parameters.

    Raises:
        TableFileError: missing, corrupted, another format, or made for another robot/parameters.
    """
    p = Path(path)
    fix = "recompute it with `fistool precompute`"
    if p.exists() and not p.is_file():
        raise TableFileError(str(p), "not a regular file (a folder, device or pipe); give an .npz")
    try:
        with np.load(p, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: np.array(z[k]) for k in _ARRAYS}
    except FileNotFoundError as err:
        raise TableFileError(str(p), f"no such file; {fix}") from err
    except Exception as err:  # noqa: BLE001 - whatever a damaged zip, npy header or deflate raises
        raise TableFileError(
            str(p), f"corrupted or not a fistool table file ({err}); {fix}"
        ) from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TableFileError(str(p), f"not a fistool table file; {fix}")
    if meta.get("version") != VERSION:
        raise TableFileError(str(p), f"table format version {meta.get('version')!r}; {fix}")
    for key, kind in _META_TYPES.items():
        value = meta.get(key)
        if not isinstance(value, kind) or not all(isinstance(v, str) for v in _items(value, key)):
            raise TableFileError(
                str(p), f"inconsistent table file (meta.{key} = {value!r:.60}); {fix}"
            )
    try:
        file_params = FISParams(**meta["params"])
        tables = FISTables(
            robot=meta["robot"],
            fingerprint=meta["fingerprint"],
            params=file_params,
            legs=tuple(meta["legs"]),
            meta=meta,
            **arrays,
        )
    except (TypeError, ValueError, KeyError) as err:
        raise TableFileError(str(p), f"inconsistent table file ({err}); {fix}") from err
    if robot is not None and robot != tables.robot:
        raise TableFileError(str(p), f"made for robot {tables.robot!r}, not {robot!r}; {fix}")
    if fingerprint is not None and fingerprint != tables.fingerprint:
        raise TableFileError(str(p), f"made from another URDF or override of {tables.robot}; {fix}")
    if params is not None and params != file_params:
        diff = [
            f"{k}: file {getattr(file_params, k)!r} vs {getattr(params, k)!r}"
            for k in asdict(params)
            if getattr(params, k) != getattr(file_params, k)
        ]
        raise TableFileError(str(p), f"made with other parameters ({'; '.join(diff)}); {fix}")
    return tables
