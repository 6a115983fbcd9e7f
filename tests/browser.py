"""The browser of the browser tests: Debian's headless Chromium (``apt-get install chromium``), driven by
Playwright through ``executable_path`` (Playwright's own browser download is not used)."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")


def chromium() -> Path | None:
    """The Chromium to drive: Debian's, else one on ``PATH``."""
    if CHROMIUM.exists():
        return CHROMIUM
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    return None if found is None else Path(found)


def missing_browser() -> str | None:
    """Why the browser tests cannot run here, or None."""
    if importlib.util.find_spec("playwright") is None:
        return "the playwright package is not installed (pip install playwright)"
    if chromium() is None:
        return f"no Chromium at {CHROMIUM} or on PATH (apt-get install chromium)"
    return None
