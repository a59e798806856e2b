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
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise output_error(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        ordinary_mode(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise output_error(path, exc) from None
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


def check_writable(path: str | os.PathLike[str], *, overwrite: bool, directory: bool = False) -> None:
    """Refuse an output path before any work is done for it.

    The check creates and removes a temporary file where the output would go, so a place that
    looks writable but is not (``/proc``, a read-only mount, a full disk) is refused too.

    Args:
        path: The file (or, with ``directory``, the directory) to be written; its missing parent
            directories would be created.
        overwrite: Whether an existing file may be replaced.
        directory: Whether the output is a directory (an existing one is then not refused here).

    Raises:
        FileExistsError: If the file exists and ``overwrite`` is false.
        IsADirectoryError: If a file's path is a directory.
        NotADirectoryError: If the path of a directory output, or an ancestor, is a file.
        PermissionError: If nothing can be written where the output would go.
    """
    path = Path(path)
    if directory:
        if path.exists() and not path.is_dir():
            raise NotADirectoryError(f"{path}: is a file, not a directory")
    elif path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory, not a file")
    if not overwrite and path.exists() and not directory:
        raise FileExistsError(f"{path} exists (pass --overwrite to replace it)")
    parent = path.absolute() if directory else path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise NotADirectoryError(f"{path}: {parent} is a file, not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=".kitchen-sim-probe.", dir=parent)
    except OSError as exc:
        raise PermissionError(f"{path}: cannot write in {parent} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def output_error(path: str | os.PathLike[str], exc: OSError) -> OSError:
    """The error for an output that could not be written, naming the user's path, not a temporary file.

    Args:
        path: The output the caller was writing.
        exc: What the operating system raised.

    Returns:
        An error of the same type whose message is one line naming ``path``.
    """
    return type(exc)(f"{path}: cannot write it ({exc.strerror or exc})")
