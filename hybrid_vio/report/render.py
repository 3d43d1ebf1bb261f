"""report.html (one self-contained file: inline CSS, images embedded as base64 PNG, no network)
and report.md, from the same sections."""

from __future__ import annotations

import html
from pathlib import Path

from hybrid_vio.report.blocks import Section, block_html, block_md

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#1d2730;background:#f4f6f8}
header{background:#0d3b4f;color:#fff;padding:18px 32px}
header h1{margin:0 0 4px;font-size:1.5em}header p{margin:0;opacity:.85}
nav{padding:8px 32px;background:#e3eaef;font-size:.9em}nav a{margin-right:14px;color:#0d3b4f}
main{max-width:1180px;margin:0 auto;padding:8px 24px 40px}
section{background:#fff;border-radius:6px;padding:6px 20px 14px;margin:16px 0;box-shadow:0 1px 2px #0002}
h2{font-size:1.2em;border-bottom:1px solid #dde3e8;padding-bottom:6px}
.badge{font-size:.7em;padding:2px 8px;border-radius:10px;margin-left:8px;vertical-align:middle;color:#fff}
.b-ok{background:#2e7d32}.b-degraded{background:#ef8f00}.b-failed{background:#c62828}.b-notrun{background:#78909c}
table{border-collapse:collapse;margin:8px 0;font-size:.92em}
td,th{border:1px solid #dde3e8;padding:4px 10px;text-align:left;vertical-align:top}
th{background:#eef2f5}table.kv th{font-weight:600;white-space:nowrap}caption{caption-side:top;text-align:left;color:#556;padding:4px 0}
figure{margin:8px 0}figure img{max-width:100%;border:1px solid #dde3e8}
figcaption{font-size:.85em;color:#556}
.gallery{display:grid;grid-template-columns:repeat(auto-fill,minmax(340px,1fr));gap:10px}
.notrun{background:#f1f3f5;border-left:4px solid #78909c;padding:8px 12px}
"""

# Marks on <body> whether every image decoded (tests read them from the DOM); no network is used.
CHECK_SCRIPT = """
window.addEventListener('load',function(){var im=document.images,ok=0;
for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}
document.body.setAttribute('data-images-total',im.length);
document.body.setAttribute('data-images-loaded',ok);});
"""


def _badge(status: str) -> str:
    if not status:
        return ""
    cls = {"ok": "b-ok", "degraded": "b-degraded", "failed": "b-failed"}.get(status, "b-notrun")
    return f'<span class="badge {cls}">{html.escape(status)}</span>'


def page_html(title: str, subtitle: str, sections: list[Section], folder: Path) -> str:
    """The whole page; figures are read from ``folder`` and embedded."""
    e = html.escape
    nav = "".join(f'<a href="#{e(s.section_id)}">{e(s.title)}</a>' for s in sections)
    body = "".join(
        f'<section id="{e(s.section_id)}" data-status="{e(s.status)}"><h2>{e(s.title)}{_badge(s.status)}</h2>'
        + "".join(block_html(b, folder) for b in s.blocks)
        + "</section>"
        for s in sections
    )
    return (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width,initial-scale=1"><title>{e(title)}</title>'
        f"<style>{CSS}</style></head><body><header><h1>{e(title)}</h1><p>{e(subtitle)}</p></header>"
        f"<nav>{nav}</nav><main>{body}</main><script>{CHECK_SCRIPT}</script></body></html>\n"
    )


def page_md(title: str, subtitle: str, sections: list[Section]) -> str:
    parts = [f"# {title}", "", subtitle, ""]
    for s in sections:
        parts += [f"## {s.title}" + (f" ({s.status})" if s.status else ""), ""]
        for b in s.blocks:
            parts += [block_md(b), ""]
    return "\n".join(parts)
