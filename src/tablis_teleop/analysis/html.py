"""HTML pieces of the reports: one self-contained page, tables, inlined PNG figures.

No JavaScript and no external resource: figures are ``data:`` URIs, the style
sheet is inline, so a report is one file that can be mailed or archived.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from pathlib import Path

CSS = """
body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#eee} td.num{text-align:right;font-family:monospace}
tr.section td{background:#f4f4f4;font-weight:bold}
.better{background:#d8f0d8} .within{background:#eef6ee} .worse{background:#f8dcdc}
.unclear,.nodata{background:#f3f3f3}
.warn{background:#fff3cd;border:1px solid #e0c060;padding:.5em 1em}
.skip{color:#777} figure{margin:1.5em 0} img{max-width:100%;border:1px solid #ddd}
.note{font-size:13px;color:#444} code{font-size:12px}
"""

e = html.escape


def page(title: str, body: Iterable[str]) -> str:
    """A whole HTML document: ``title`` as <title> and <h1>, then ``body``."""
    return "\n".join([
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
        f"<style>{CSS}</style></head><body><h1>{e(title)}</h1>",
        *body,
        "</body></html>",
    ])  # fmt: skip


def table(
    header: Sequence[str],
    rows: Iterable[Sequence[str]],
    numeric: Sequence[int] = (),
    row_class: Sequence[str] | None = None,
    css_id: str | None = None,
    titles: Sequence[str] | None = None,
) -> str:
    """A table of already formatted text cells; columns in ``numeric`` right-aligned.

    ``row_class`` gives each row a CSS class ("section" for a group heading
    row, a verdict to colour it); ``titles`` a tooltip on each row's first cell.
    """
    ident = f" id='{e(css_id)}'" if css_id else ""
    out = [f"<table{ident}><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>"]
    for i, row in enumerate(rows):
        cls = f" class='{e(row_class[i])}'" if row_class and row_class[i] else ""
        cells = "".join(f"<td class='num'>{e(c)}</td>" if j in numeric else f"<td>{e(c)}</td>"
                        for j, c in enumerate(row))  # fmt: skip
        if titles and titles[i]:
            cells = cells.replace("<td", f"<td title='{e(titles[i])}'", 1)
        out.append(f"<tr{cls}>{cells}</tr>")
    out.append("</table>")
    return "".join(out)


def png_data_uri(path: Path) -> str:
    """``path`` (a PNG) as a ``data:`` URI."""
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode("ascii")


def figure(path: Path, alt: str, caption: str) -> str:
    """One inlined figure with its caption."""
    return (f"<figure><img alt='{e(alt)}' src='{png_data_uri(path)}'>"
            f"<figcaption>{e(caption)}</figcaption></figure>")  # fmt: skip


def bullet_list(items: Iterable[str], css_class: str = "") -> str:
    """``<ul>`` of already escaped HTML items."""
    cls = f" class='{css_class}'" if css_class else ""
    return f"<ul{cls}>" + "".join(f"<li>{i}</li>" for i in items) + "</ul>"


def fmt(v: object) -> str:
    """A metric value as text: 4 significant digits, ``–`` for none, yes/no for flags."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list | tuple):
        return ", ".join(fmt(x) for x in v) or "(none)"
    return str(v)


def unit_text(unit: str) -> str:
    """A unit for the table: dimensionless "1" reads "ratio", none stays empty."""
    return "ratio" if unit == "1" else unit
