"""Checks that an output path can be written, made before any work (one line naming the path).

Light (no numpy, no torch): every command checks its ``--out`` (or ``--frames``) with these
before it loads or computes anything, so a path under a file, a directory where a file is
expected or a read-only folder is one ``rbsl-lab: error: ...`` line, not a traceback after
minutes of work.
"""

from __future__ import annotations

import os
from pathlib import Path

from rbsl_lab.errors import InvalidOptionError


def nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (a broken link counts as existing)."""
    folder = path
    while not folder.exists() and not folder.is_symlink() and folder != folder.parent:
        folder = folder.parent
    return folder


def check_folder_target(path: Path, flag: str, target: Path | None = None) -> None:
    """Refuse ``path`` as a folder to write into (made if missing) unless that can work.

    Args:
        path: The folder.
        flag: The option that named it (for the message).
        target: What the option named, if not ``path`` itself (a file to write in ``path``).

    Raises:
        InvalidOptionError: ``path`` (or an ancestor it would be made below) is a file or a
            broken link, or the folder that would hold it is not writable.
    """
    shown = target or path
    found = nearest_existing(path)
    if found.is_symlink() and not found.exists():
        raise InvalidOptionError(f"{flag} {shown}: {found} is a broken symbolic link")
    if not found.is_dir():
        if found == shown:
            raise InvalidOptionError(f"{flag} {shown}: is a file, not a folder")
        raise InvalidOptionError(f"{flag} {shown}: {found} is a file, so {shown} cannot be made below it")
    if not os.access(found, os.W_OK | os.X_OK):
        raise InvalidOptionError(f"{flag} {shown}: {found} is not writable")


def check_file_target(path: Path, flag: str) -> None:
    """Refuse ``path`` as a file to write (its folder made if missing) unless that can work.

    Raises:
        InvalidOptionError: ``path`` is a directory, or its folder fails :func:`check_folder_target`.
    """
    if path.is_dir():
        raise InvalidOptionError(f"{flag} {path}: is a directory, not a file")
    check_folder_target(path.parent, flag, target=path)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (parents made)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
