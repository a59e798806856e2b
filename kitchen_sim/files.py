"""Atomic file writes: a file appears whole or not at all, and nothing is half-overwritten."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_bytes_atomically(path: str | os.PathLike[str], data: bytes, *, overwrite: bool = True) -> Path:
    """Write a file through a temporary sibling and an atomic rename.

    Args:
        path: The file to write.
        data: Its content.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.

    Raises:
        FileExistsError: If the file exists and ``overwrite`` is false.
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise FileExistsError(f"{path} exists (pass --overwrite to replace it)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        ordinary_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def ordinary_mode(path: str | os.PathLike[str]) -> None:
    """Give a file or directory made by ``tempfile`` (0600, 0700) the mode ``open`` or ``mkdir`` would.

    Args:
        path: The file or directory.
    """
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, (0o777 if Path(path).is_dir() else 0o666) & ~umask)


def write_text_atomically(path: str | os.PathLike[str], text: str, *, overwrite: bool = True) -> Path:
    """Write a UTF-8 text file atomically.

    Args:
        path: The file to write.
        text: Its content.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.
    """
    return write_bytes_atomically(path, text.encode("utf-8"), overwrite=overwrite)


def check_writable(path: str | os.PathLike[str], *, overwrite: bool) -> None:
    """Refuse an output path before any work is done for it.

    Args:
        path: The file to be written (its missing parent directories would be created).
        overwrite: Whether an existing file may be replaced.

    Raises:
        FileExistsError: If the file exists and ``overwrite`` is false.
        IsADirectoryError: If the path is a directory.
        NotADirectoryError: If an ancestor is a file.
        PermissionError: If the directory it would be written in cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory, not a file")
    if not overwrite and path.exists():
        raise FileExistsError(f"{path} exists (pass --overwrite to replace it)")
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise NotADirectoryError(f"{path}: {parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(f"{path}: cannot write in {parent}")
