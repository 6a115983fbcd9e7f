"""The batch report: one static HTML page that needs nothing but itself.

The page holds the very tables the terminal shows (Rich tables, turned into HTML ``<table>`` s), the
figures as PNG embedded in ``data:`` URIs, and the config that produced it. The CSS is inline and
nothing is fetched, so the file can be mailed, archived or opened offline.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from html import escape
from pathlib import Path

from rich.table import Table
from rich.text import Text

from arena import __version__
from arena.core.files import write_text

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2rem auto; max-width: 72rem; padding: 0 1rem; color: #222; }
h1 { font-size: 1.6rem; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2rem; margin-top: 2.5rem; }
table { border-collapse: collapse; margin: 1rem 0; font-size: .9rem; }
caption { caption-side: top; text-align: left; font-weight: 600; padding: .3rem 0; }
th, td { border: 1px solid #ccc; padding: .25rem .6rem; }
th { background: #f2f2f2; } .left { text-align: left; } .center { text-align: center; } .right { text-align: right; }
tr.section-end td { border-bottom: 2px solid #888; }
p.note { color: #555; font-size: .85rem; } pre.error { color: #b00; background: #fff4f4; }
figure { margin: 1rem 0; } figcaption { color: #555; font-size: .85rem; }
pre { background: #f6f6f6; padding: 1rem; overflow-x: auto; }
"""


@dataclass(frozen=True)
class Plot:
    """A figure: a caption and PNG bytes."""

    caption: str
    png: bytes


@dataclass
class Section:
    """One job's part of the report."""

    title: str
    tables: list[Table] = field(default_factory=list)
    plots: list[Plot] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)  # shown preformatted: tracebacks keep their lines


def _plain(cell: object) -> str:
    """A Rich cell (markup string or Text) as escaped plain text."""
    text = cell.plain if isinstance(cell, Text) else Text.from_markup(str(cell)).plain
    return escape(text)


def html_table(table: Table) -> str:
    """A Rich table as an HTML table: same title (as caption), headers, rows, alignment and footnote."""
    columns = [list(column.cells) for column in table.columns]
    aligns = [column.justify if column.justify in ("left", "center", "right") else "left" for column in table.columns]
    lines = ["<table>"]
    if table.title:
        lines.append(f"<caption>{_plain(table.title)}</caption>")
    headers = "".join(f'<th class="{a}">{_plain(c.header)}</th>' for a, c in zip(aligns, table.columns, strict=True))
    lines.append(f"<thead><tr>{headers}</tr></thead>")
    lines.append("<tbody>")
    for index, row in enumerate(table.rows):
        end = ' class="section-end"' if row.end_section else ""
        cells = "".join(
            f'<td class="{a}">{_plain(column[index])}</td>' for a, column in zip(aligns, columns, strict=True)
        )
        lines.append(f"<tr{end}>{cells}</tr>")
    lines.append("</tbody></table>")
    if table.caption:
        lines.append(f'<p class="note">{_plain(table.caption)}</p>')
    return "\n".join(lines)


def _plot(plot: Plot) -> str:
    data = base64.b64encode(plot.png).decode("ascii")
    caption = escape(plot.caption)
    image = f'<img src="data:image/png;base64,{data}" alt="{caption}">'
    return f"<figure>{image}<figcaption>{caption}</figcaption></figure>"


def render_report(title: str, sections: list[Section], config_text: str, generated_at: str) -> str:
    """The whole page."""
    body = [f"<h1>{escape(title)}</h1>", f'<p class="note">arena {escape(__version__)}, {escape(generated_at)}</p>']
    for section in sections:
        body.append(f"<section><h2>{escape(section.title)}</h2>")
        body += [f'<pre class="error">{escape(error)}</pre>' for error in section.errors]
        body += [f'<p class="note">{escape(note)}</p>' for note in section.notes]
        body += [html_table(table) for table in section.tables]
        body += [_plot(plot) for plot in section.plots]
        body.append("</section>")
    body.append(f'<section><h2>Config</h2><pre id="config">{escape(config_text)}</pre></section>')
    head = f'<head><meta charset="utf-8"><title>{escape(title)}</title><style>{STYLE}</style></head>'
    return f'<!DOCTYPE html>\n<html lang="en">{head}\n<body>\n' + "\n".join(body) + "\n</body></html>\n"


def write_report(path: Path, title: str, sections: list[Section], config_text: str, generated_at: str) -> None:
    """Render the page and write it atomically."""
    write_text(path, render_report(title, sections, config_text, generated_at))
