"""Output files written whole or not at all.

Every table file, report and figure is written to a temporary file beside its target and
renamed onto it only once the write (and its close, where a full disk shows) has succeeded, so a
full disk, an interrupt or a crash never leaves a truncated or empty file under the real name,
and an older complete file is kept. Logs are the exception: a run streams its MCAP log so that a
killed run still leaves everything up to its last flush (:mod:`fistool.log.writer`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from fistool.errors import OutputFileError


def check_output_file(path: str | Path) -> Path:
    """``path`` as a file fistool may write: not a folder, a device or a pipe."""
    p = Path(path)
    if p.is_dir():
        raise OutputFileError(str(p), "is a folder; give a file name")
    if p.exists() and not p.is_file():
        raise OutputFileError(
            str(p), "is not a regular file (a device or a pipe); give a file name"
        )
    return p


def make_folder(path: str | Path, target: str | Path | None = None) -> Path:
    """Create folder ``path`` (and its parents) for ``target`` (default: the folder itself),
    or say which part of the path is in the way, naming ``target``."""
    p = Path(path)
    name = str(target if target is not None else p)
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                raise OutputFileError(
                    name, f"cannot create its folder: {q} is a file; choose another --out"
                )
            break
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputFileError(
            name, f"cannot create its folder {p} ({err.strerror}); choose another --out"
        ) from err
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) to write to; renamed onto ``path`` when the
    block ends without error, removed when it raises."""
    p = check_output_file(path)
    make_folder(p.parent, p)
    fd, name = tempfile.mkstemp(dir=p.parent, prefix=f".{p.stem}-", suffix=f".part{p.suffix}")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would make reports private
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode())


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
