"""One claim on an output folder, for every command that fills one (``arena train``, ``arena experiment``,
``arena batch``): a folder is written into only when it is new, empty, or already this kind of run's with
this config, so that no run ever writes over files it did not make.

The claim is a marker file in the folder, :data:`MARKER`, that names the kind of run and its config's digest. A folder
without one is taken when it is empty (the temporary files of a killed write aside); the marker is written then.
Anything else is refused with one line saying what the folder holds.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from arena.core.errors import UserError
from arena.core.files import PARTIAL, parse_json, publish, temporary_beside

MARKER = ".arena-run"


class FolderError(UserError):
    """An output folder that holds something else than this run."""


def _marker(folder: Path) -> dict[str, str] | None:
    """The folder's claim, or None without a marker; a marker that cannot be read is refused."""
    path = folder / MARKER
    if not path.is_file():
        return None
    try:
        claim = parse_json(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise FolderError(f"cannot read {path}, the claim on {folder}: {error}; use another folder") from None
    if not isinstance(claim, dict) or not {"kind", "config"} <= set(claim):
        raise FolderError(f"{path} is not a claim on {folder}; use another folder")
    return claim


def claim_folder(
    folder: Path,
    kind: str,
    digest: str,
    explain: Callable[[Path], str | None] | None = None,
) -> bool:
    """Claim ``folder`` for a run of ``kind`` (``"train"``...) whose config has ``digest``, making it if it does not
    exist; whether it already held this run (a resume). ``explain`` may say how the run a folder holds differs
    from this one, for the refusal."""
    if folder.exists() and not folder.is_dir():
        raise FolderError(f"{folder} is a file, not an output folder")
    claim = _marker(folder) if folder.is_dir() else None
    if claim is not None:
        if claim["kind"] != kind:
            raise FolderError(f"{folder} holds a {claim['kind']}, not a {kind}; use another folder")
        if claim["config"] != digest:
            raise FolderError(
                (explain(folder) if explain is not None else None)
                or f"{folder} holds another {kind} (config {claim['config'][:12]}, this one {digest[:12]}); "
                "rerun that run's own command to resume it, or use another folder"
            )
        return True
    held = folder.is_dir() and [path.name for path in folder.iterdir() if PARTIAL not in path.name]
    if held and MARKER in held:  # another run claimed it since the marker was read: is it this one?
        if not (folder / MARKER).is_file():
            raise FolderError(f"{folder / MARKER} is not a claim on {folder}; use another folder")
        return claim_folder(folder, kind, digest, explain)
    if held:
        raise FolderError(f"{folder} is not empty and holds no {kind} to resume; use a new or empty folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise FolderError(f"cannot create {folder}: {error.strerror}") from None
    if not _place_marker(folder, kind, digest):  # another run claimed it meanwhile: is it this one?
        return claim_folder(folder, kind, digest, explain)
    return False


def _place_marker(folder: Path, kind: str, digest: str) -> bool:
    """Write the marker whole, and only if none is there yet (a run started at the same moment may have
    placed its own); whether this one placed it."""
    marker = folder / MARKER
    with temporary_beside(marker) as temporary:
        temporary.write_text(json.dumps({"kind": kind, "config": digest}) + "\n", encoding="utf-8")
        return publish(temporary, marker)
