"""The few building blocks a report section is made of, and their HTML and Markdown forms.

A section function (sections.py) returns a :class:`Section` of blocks; the page writers
(render.py) turn the same blocks into report.html and report.md, so both say the same thing.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path

from hybrid_vio.report.results import Figure


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]  # () for a key-value table (the first column heads each row)
    rows: tuple[tuple[str, ...], ...]
    table_id: str = ""  # an id for the HTML table (tests and scripts find it)
    caption: str = ""


@dataclass(frozen=True)
class Image:
    figure: Figure


@dataclass(frozen=True)
class Gallery:
    figures: tuple[Figure, ...]


@dataclass(frozen=True)
class NotRunNote:
    """A stage that did not run: said plainly, with no number in its place."""

    what: str
    reason: str


Block = Para | Table | Image | Gallery | NotRunNote


@dataclass(frozen=True)
class Section:
    section_id: str
    title: str
    blocks: tuple[Block, ...]
    status: str = ""  # a short badge: ok, degraded, failed, not run


def _img_html(fig: Figure, folder: Path) -> str:
    data = base64.b64encode((folder / fig.file).read_bytes()).decode("ascii")
    cap = html.escape(fig.caption)
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{cap}" data-file="{html.escape(fig.file)}">'
        f"<figcaption>{cap}</figcaption></figure>"
    )


def block_html(b: Block, folder: Path) -> str:
    """One block as HTML; images are read from ``folder`` and embedded (base64 PNG)."""
    e = html.escape
    if isinstance(b, Para):
        return f"<p>{e(b.text)}</p>"
    if isinstance(b, NotRunNote):
        return f'<p class="notrun"><strong>{e(b.what)}: not run.</strong> {e(b.reason)}</p>'
    if isinstance(b, Image):
        return _img_html(b.figure, folder)
    if isinstance(b, Gallery):
        return '<div class="gallery">' + "".join(_img_html(f, folder) for f in b.figures) + "</div>"
    head = "<thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in b.header) + "</tr></thead>" if b.header else ""
    cell = "th" if not b.header else "td"  # a key-value table: the keys are row headers
    body = "".join(
        "<tr>" + "".join(f"<{cell if k == 0 else 'td'}>{e(c)}</{cell if k == 0 else 'td'}>" for k, c in enumerate(row)) + "</tr>"
        for row in b.rows
    )
    tid = f' id="{e(b.table_id)}"' if b.table_id else ""
    cap = f"<caption>{e(b.caption)}</caption>" if b.caption else ""
    return f"<table{tid}{'' if b.header else ' class=kv'}>{cap}{head}<tbody>{body}</tbody></table>"


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def block_md(b: Block) -> str:
    """One block as Markdown; images are linked by their file beside report.md."""
    if isinstance(b, Para):
        return b.text
    if isinstance(b, NotRunNote):
        return f"**{b.what}: not run.** {b.reason}"
    if isinstance(b, Image):
        return f"![{b.figure.caption}]({b.figure.file})"
    if isinstance(b, Gallery):
        return "\n".join(f"![{f.caption}]({f.file})" for f in b.figures)
    lines = [f"*{b.caption}*", ""] if b.caption else []
    width = len(b.header) if b.header else len(b.rows[0]) if b.rows else 1
    lines.append("| " + " | ".join(_md_cell(h) for h in (b.header or ("",) * width)) + " |")
    lines.append("|" + "---|" * width)
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
    return "\n".join(lines)


def table_text(t: Table) -> str:
    """A table as aligned plain text, for the terminal (a key-value table without a header)."""
    cols = [max(len(str(x)) for x in col) for col in zip(*([t.header] if t.header else []), *t.rows)]
    fmt = "  ".join(f"{{:<{w}}}" for w in cols)
    out = [fmt.format(*t.header), fmt.format(*("-" * w for w in cols))] if t.header else []
    out += [fmt.format(*row) for row in t.rows]
    return "\n".join(line.rstrip() for line in out)
