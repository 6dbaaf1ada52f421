"""File helpers: atomic writes (nothing half-written on failure, modes from the umask), capped and versioned reads."""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from kneewalker.walker import validate
from kneewalker.walker.errors import DataFileError


def file_mode() -> int:
    """The mode a new file gets from the process umask (0o666 & ~umask), as ``open`` would give it."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def replace_atomic(path: str | Path, write: Callable[[str], None], suffix: str = ".tmp") -> Path:
    """Write ``path`` by ``write(temporary name)`` in the same folder, then rename it into place.

    The temporary name is unique and removed on any failure, so nothing half-written is left; the file
    gets the mode the umask gives new files. An OS error names ``path``, not the temporary file.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
        os.close(fd)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    try:
        write(tmp)
        os.chmod(tmp, file_mode())
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "is a folder", str(path))
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`replace_atomic`)."""
    return replace_atomic(path, lambda tmp: Path(tmp).write_text(text))


def read_capped(path: str | Path, kind: str, limit: int = validate.MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a file of at most ``limit`` bytes (read no further, so a device cannot hang it)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except FileNotFoundError as exc:
        raise DataFileError(f"{path}: {kind} file not found") from exc
    except IsADirectoryError as exc:
        raise DataFileError(f"{path}: is a folder, not a {kind} file") from exc
    except OSError as exc:
        raise DataFileError(f"{path}: cannot read the {kind} file ({exc.strerror or exc})") from exc
    if len(data) > limit:
        raise DataFileError(f"{path}: larger than the {limit // 2**20} MiB a {kind} file may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{path}: not a UTF-8 text {kind} file ({exc.reason} at byte {exc.start})") from exc


def read_json(path: str | Path, kind: str) -> Any:
    """Parse a JSON file; a missing, oversized or unreadable one raises :class:`DataFileError` naming ``kind``."""
    text = read_capped(path, kind)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{path}: not a JSON {kind} file ({exc})") from exc
    except RecursionError as exc:
        raise DataFileError(f"{path}: not a {kind} file (JSON nested too deeply)") from exc


def check_format(data: Any, source: str, fmt: str, version: int, what: str) -> None:
    """Raise :class:`DataFileError` unless ``data`` is a dict of format ``fmt`` and version ``version``."""
    if not isinstance(data, dict) or data.get("format") != fmt:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise DataFileError(f"{source}: not a kneewalker {what} (format {found!r})")
    if data.get("version") != version:
        raise DataFileError(f"{source}: {what} file version {data.get('version')!r}, this kneewalker reads {version}")
