"""Result files written atomically: a reader never sees half a file, and a crash never leaves one."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from arena import __version__


def write_bytes(path: Path, data: bytes) -> None:
    """Write a file atomically: a temporary file beside it, renamed into place, with the permissions
    a plain new file gets (the temporary file's own are private)."""
    umask = os.umask(0)
    os.umask(umask)
    with tempfile.NamedTemporaryFile("wb", dir=path.parent, prefix=f".{path.name}.", delete=False) as tmp:
        tmp.write(data)
    os.chmod(tmp.name, 0o666 & ~umask)
    os.replace(tmp.name, path)


def write_text(path: Path, text: str) -> None:
    """Write a UTF-8 text file atomically (:func:`write_bytes`)."""
    write_bytes(path, text.encode())


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """Write JSON atomically, with the command line and version."""
    document = {"arena_version": __version__, "command": sys.argv, **payload}
    write_text(path, json.dumps(document, indent=2))
