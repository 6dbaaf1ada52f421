"""File helpers: atomic writes (nothing half-written on failure) and versioned JSON reads."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from kneewalker.walker.errors import DataFileError


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_json(path: str | Path, kind: str) -> Any:
    """Parse a JSON file; a missing or unreadable one raises :class:`DataFileError` naming ``kind``."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise DataFileError(f"{path}: {kind} file not found") from exc
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFileError(f"{path}: not a JSON {kind} file ({exc})") from exc


def check_format(data: Any, source: str, fmt: str, version: int, what: str) -> None:
    """Raise :class:`DataFileError` unless ``data`` is a dict of format ``fmt`` and version ``version``."""
    if not isinstance(data, dict) or data.get("format") != fmt:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise DataFileError(f"{source}: not a kneewalker {what} (format {found!r})")
    if data.get("version") != version:
        raise DataFileError(f"{source}: {what} file version {data.get('version')!r}, this kneewalker reads {version}")
