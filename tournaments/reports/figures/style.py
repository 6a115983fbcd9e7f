"""What every figure shares: how a figure is made and how it becomes a PNG (one resolution, one layout)."""

from __future__ import annotations

import io

from matplotlib.figure import Figure

DPI = 110


def new_figure(width: float, height: float) -> Figure:
    """An empty figure of ``width`` × ``height`` inches whose layout keeps titles, labels and colour
    bars from overlapping."""
    return Figure(figsize=(width, height), layout="constrained")


def to_png(figure: Figure) -> bytes:
    """The figure as PNG bytes, cropped to what it draws."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    return buffer.getvalue()
