"""One self-contained HTML page: inline CSS, figures as base64 PNG, no script, no network."""
from __future__ import annotations

import html

from .blocks import Figure, Note, Section, Table

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; margin: 0;
       color: #1b1b1b; background: #fff; line-height: 1.45; font-size: 15px; }
main { max-width: 1100px; margin: 0 auto; padding: 12px 20px 40px; }
h1 { font-size: 1.6em; margin: 0.4em 0 0.2em; }
h2 { font-size: 1.3em; border-bottom: 2px solid #ccd; padding-bottom: 3px; margin-top: 1.8em; }
h3 { font-size: 1.1em; margin-top: 1.4em; }
h4 { font-size: 0.98em; margin: 1.1em 0 0.3em; }
figure { margin: 0.6em 0 1.4em; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #e3e3e8; }
figcaption, .caption { font-size: 0.87em; color: #333; margin-top: 0.35em; overflow-wrap: anywhere; }
code, .cmd { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: 0.85em; }
.cmd { display: block; background: #f4f4f7; padding: 2px 6px; margin: 2px 0; white-space: pre-wrap;
       overflow-wrap: anywhere; }
.tablewrap { max-width: 100%; overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.8em; margin: 0.3em 0; }
th, td { border: 1px solid #d6d6de; padding: 2px 5px; text-align: right; vertical-align: top; }
td { white-space: nowrap; }
th, td.text { overflow-wrap: normal; word-break: keep-all; hyphens: none; }
th { background: #eef0f6; text-align: center; }
td.text { text-align: left; white-space: normal; min-width: 4em; }
td.pass, span.pass { background: #dff3e1; color: #14561b; }
td.fail, span.fail { background: #fbe0de; color: #8a1410; font-weight: 600; }
.note { background: #f6f6fa; border-left: 4px solid #99a; padding: 6px 10px; font-size: 0.9em; }
.missing { background: #fff6e0; border-left: 4px solid #d9a400; }
.warning { background: #fdeeee; border-left: 4px solid #c44; }
nav ol { columns: 2; font-size: 0.9em; }
.meta td { text-align: left; }
.verdict { font-size: 1.1em; font-weight: 600; padding: 4px 8px; display: inline-block; }
a.csv { font-size: 0.85em; }
"""


def esc(s) -> str:
    return html.escape(str(s), quote=True)


def breakable(s) -> str:
    """``s`` escaped, with a line-break opportunity (``<wbr>``) after each underscore: a table
    header wraps at its spaces and underscores only (``power_free`` as ``power_`` / ``free``),
    never inside a word (the CSS's ``overflow-wrap: normal``; a text cell wraps at its spaces)."""
    return esc(s).replace("_", "_<wbr>")


def table_html(t: Table, csv_href: str | None, level: int = 4) -> str:
    shown = t.shown if t.shown is not None else t.data.astype(str)
    out = [f'<section class="table" id="{esc(t.key)}">', f"<h{level}>{esc(t.title)}</h{level}>"]
    out.append('<div class="tablewrap"><table>')
    out.append("<thead><tr>" + "".join(f"<th>{breakable(c)}</th>" for c in shown.columns)
               + "</tr></thead>")
    out.append("<tbody>")
    for i in range(len(shown)):
        cells = []
        for j, col in enumerate(shown.columns):
            v = shown.iat[i, j]
            cls = []
            if t.classes is not None and i < len(t.classes) and j < t.classes.shape[1] and t.classes.iat[i, j]:
                cls.append(str(t.classes.iat[i, j]))
            if not _numeric(v):
                cls.append("text")
            c = f' class="{" ".join(cls)}"' if cls else ""
            cells.append(f"<td{c}>{esc(v)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table></div>")
    cap = t.caption
    if csv_href:
        cap += f' <a class="csv" href="{esc(csv_href)}">data (CSV)</a>'
    out.append(f'<p class="caption">{cap}</p>')
    out.extend(f'<code class="cmd">$ {esc(c)}</code>' for c in t.commands)
    out.append("</section>")
    return "\n".join(out)


def _numeric(v) -> bool:
    try:
        float(str(v))
        return True
    except ValueError:
        return str(v) == ""


def figure_html(f: Figure, csv_href: str | None, number: int) -> str:
    cap = f"<b>Figure {number}. {esc(f.title)}.</b> {esc(f.caption)}"
    if csv_href:
        cap += f' <a class="csv" href="{esc(csv_href)}">data (CSV)</a>'
    cmds = "".join(f'<code class="cmd">$ {esc(c)}</code>' for c in f.commands)
    w = f' width="{f.width_px}"' if f.width_px else ""
    return (f'<figure id="{esc(f.key)}"><img alt="{esc(f.title)}"{w} '
            f'src="data:image/png;base64,{f.png_b64}">'
            f"<figcaption>{cap}{cmds}</figcaption></figure>")


def note_html(n: Note) -> str:
    cls = {"missing": "note missing", "warning": "note warning"}.get(n.kind, "note")
    return f'<p class="{cls}">{n.text}</p>'


class Renderer:
    def __init__(self, csv_names: dict):
        self.csv = csv_names
        self.nfig = 0

    def block(self, b, level) -> str:
        if isinstance(b, Figure):
            self.nfig += 1
            return figure_html(b, self.csv.get(b.key), self.nfig)
        if isinstance(b, Table):
            return table_html(b, self.csv.get(b.key), level)
        if isinstance(b, Note):
            return note_html(b)
        return f"<p>{esc(b)}</p>"

    def section(self, s: Section, level=2, anchor="") -> str:
        a = anchor or s.anchor
        out = [f'<section id="{esc(a)}"><h{level}>{esc(s.title)}</h{level}>']
        if s.intro:
            out.append(f"<p>{esc(s.intro)}</p>")
        out.extend(self.block(b, level + 1) for b in s.blocks)
        for sub in s.subsections:
            out.append(self.section(sub, level + 1, anchor=f"{a}-{sub.anchor}"))
        out.append("</section>")
        return "\n".join(out)


def page(title: str, header_html: str, sections: list[Section], csv_names: dict) -> str:
    r = Renderer(csv_names)
    toc = "".join(f'<li><a href="#{esc(s.anchor)}">{esc(s.title)}</a></li>' for s in sections)
    body = "\n".join(r.section(s) for s in sections)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{esc(title)}</title><style>{CSS}</style></head>\n<body><main>\n"
            f"<h1>{esc(title)}</h1>\n{header_html}\n<nav><h2>Contents</h2><ol>{toc}</ol></nav>\n"
            f"{body}\n</main></body></html>\n")
