"""Robot descriptions written as xacro macros, expanded to URDF text with the ``xacro`` package.

ROS resolves ``$(find PKG)`` through its package index; here a package is found, in order, in
the folders listed by ``FISTOOL_PACKAGE_PATH`` and then ``ROS_PACKAGE_PATH`` (``os.pathsep``
separated; each either a package or a folder holding packages), then in the folders above the
file itself (a description package usually holds its own ``urdf/`` or ``xacro/`` folder). A
folder is package PKG when its ``package.xml`` names it so, or, without one, when it is called
PKG. The same roots serve ``package://PKG/...`` mesh references.
"""

from __future__ import annotations

import contextlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

from fistool.errors import RobotModelError

PACKAGE_PATH_ENV = ("FISTOOL_PACKAGE_PATH", "ROS_PACKAGE_PATH")


def is_xacro(path: Path) -> bool:
    return path.name.lower().endswith(".xacro")


def package_roots(near: Path) -> list[Path]:
    """Where packages are looked for: the environment's package paths, then ``near``'s folders."""
    roots: list[Path] = []
    for env in PACKAGE_PATH_ENV:
        roots += [Path(p) for p in os.environ.get(env, "").split(os.pathsep) if p]
    return roots + list(near.resolve().parents)


def _package_name(folder: Path) -> str | None:
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return None
    try:
        name = ET.parse(manifest).getroot().findtext("name")
    except (ET.ParseError, OSError):
        return None
    return name.strip() if name else None


def find_package(name: str, near: Path) -> Path | None:
    """The folder of package ``name`` (see the module docstring for where it is looked for)."""
    for root in package_roots(near):
        if not root.is_dir():
            continue
        if _package_name(root) == name or (root.name == name and _package_name(root) is None):
            return root
        direct = root / name
        if direct.is_dir() and _package_name(direct) in (name, None):
            return direct
        for child in sorted(p for p in root.iterdir() if p.is_dir()):
            if _package_name(child) == name:
                return child
    return None


@contextlib.contextmanager
def _resolving_packages(near: Path) -> Iterator[list[str]]:
    """xacro's ``$(find PKG)`` answered from :func:`find_package` instead of ROS's index."""
    import xacro.substitution_args as sa

    missing: list[str] = []

    def find(pkg: str) -> str:
        found = find_package(pkg, near)
        if found is None:
            missing.append(pkg)
            raise LookupError(pkg)
        return str(found)

    original = sa._eval_find
    sa._eval_find = find
    try:
        yield missing
    finally:
        sa._eval_find = original


def expand_xacro(path: Path, args: dict[str, str] | None = None) -> str:
    """The URDF text a xacro file expands to (``args``: its ``xacro:arg`` values).

    Raises:
        RobotModelError: the xacro cannot be expanded (a package not found, a macro error),
            naming the file and the fix.
    """
    import xacro

    with _resolving_packages(path) as missing:
        try:
            with open(os.devnull, "w") as null, contextlib.redirect_stderr(null):
                doc = xacro.process_file(str(path), mappings=dict(args or {}))
        except Exception as err:  # noqa: BLE001 - xacro raises its own types, XML and key errors
            if missing:
                raise RobotModelError(
                    str(path),
                    f"xacro: package {missing[0]!r} not found; add the folder holding it to "
                    f"{PACKAGE_PATH_ENV[0]} (searched also {PACKAGE_PATH_ENV[1]} and the file's "
                    "parent folders)",
                ) from err
            raise RobotModelError(str(path), f"xacro cannot expand it: {err}") from err
    return str(doc.toxml())
