"""The HTML report (tournaments.reports.html): Rich tables as HTML tables, escaped, and a page with nothing external."""

from __future__ import annotations

from rich.table import Table

from tournaments.reports.html import Plot, Section, html_table, render_report


def test_a_rich_table_becomes_an_escaped_html_table() -> None:
    table = Table(title="scores <1>", caption="a & b")
    table.add_column("player")
    table.add_column("result", justify="right")
    table.add_row("<script>alert(1)</script>", "[red]failed[/]")
    table.add_section()
    table.add_row("mean", "+1.00")
    html = html_table(table)
    assert "<caption>scores &lt;1&gt;</caption>" in html
    assert '<thead><tr><th class="left">player</th><th class="right">result</th></tr></thead>' in html
    assert (
        '<tr class="section-end"><td class="left">&lt;script&gt;alert(1)&lt;/script&gt;</td>'
        '<td class="right">failed</td></tr>'
    ) in html
    assert '<tr><td class="left">mean</td><td class="right">+1.00</td></tr>' in html
    assert '<p class="note">a &amp; b</p>' in html


def test_the_page_embeds_its_figures_and_config_and_references_nothing_outside() -> None:
    png = b"\x89PNG\r\n\x1a\nnot really"
    section = Section("job", plots=[Plot("curve", png)], notes=["a note"], errors=["x vs y failed:\nTraceback"])
    page = render_report("title", [section], 'name = "<job>"\n', "2026-01-01T00:00:00+00:00")
    assert page.startswith("<!DOCTYPE html>")
    assert '<img src="data:image/png;base64,iVBORw0KGgpub3QgcmVhbGx5" alt="curve">' in page
    assert '<pre id="config">name = &quot;&lt;job&gt;&quot;\n</pre>' in page
    assert '<pre class="error">x vs y failed:\nTraceback</pre>' in page
    assert "://" not in page and "<link" not in page and "<script" not in page
