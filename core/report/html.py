"""report.html: the report's blocks as one self-contained page.

Self-contained means a single file that shows everything offline: the style sheet and the
scripts are inline and every figure is a PNG data URI. Nothing is fetched (no scripts, fonts,
links or images from elsewhere), so the file can be mailed, archived or opened on a lab machine
as it is.

Any screen: long words (file names) wrap; a table wider than the page scrolls sideways inside
its box, with shadows at the hidden edge and a "scroll sideways" cue when it does; on a phone a
figure is shown at a legible width and scrolls the same way.
"""

from __future__ import annotations

import base64
import html

from dancebench.report.document import (
    INLINE,
    Animation,
    Block,
    Bullets,
    Heading,
    Image,
    Paragraph,
    Table,
)
from dancebench.report.player import CSS as PLAYER_CSS
from dancebench.report.player import player_html

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       max-width: 1000px; margin: 2em auto; padding: 0 1em; color: #1a1a1a; line-height: 1.45;
       overflow-wrap: anywhere; }
h1 { font-size: 1.7em; margin-bottom: 0.2em; }
p, li, h1, h2, h3 { overflow-wrap: anywhere; }
td, th { overflow-wrap: normal; }
h2 { font-size: 1.3em; border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 2em; }
h3 { font-size: 1.08em; margin-top: 1.4em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.78em; }
th, td { border: 1px solid #d8d8d8; padding: 0.25em 0.55em; vertical-align: top; }
th { background: #f3f3f3; }
td.r, th.r { text-align: right; font-variant-numeric: tabular-nums; }
tr:nth-child(even) td { background: #fafafa; }
code { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 0.9em;
       background: #f2f2f2; padding: 0 0.2em; border-radius: 3px; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
.figure-wrap { overflow-x: auto; }
@media (max-width: 720px) {
  body { margin: 1em auto; }
  .figure-wrap img { width: 760px; max-width: none; }
  .figure-wrap + .cue { display: block; }
}
figcaption { font-size: 0.85em; color: #555; }
nav { background: #f7f7f7; padding: 0.5em 1em; border-radius: 4px; font-size: 0.9em;
      display: flex; flex-wrap: wrap; gap: 0.2em 1.2em; }
.table-wrap { overflow-x: auto; max-width: 100%;
  background: linear-gradient(to right, #fff 30%, rgba(255,255,255,0)),
              linear-gradient(to left, #fff 30%, rgba(255,255,255,0)) 100% 0,
              radial-gradient(farthest-side at 0 50%, rgba(0,0,0,.25), rgba(0,0,0,0)),
              radial-gradient(farthest-side at 100% 50%, rgba(0,0,0,.25), rgba(0,0,0,0)) 100% 0;
  background-repeat: no-repeat; background-size: 40px 100%, 40px 100%, 14px 100%, 14px 100%;
  background-attachment: local, local, scroll, scroll; }
.cue { display: none; font-size: 0.78em; color: #8a4b00; margin: 0.2em 0; }
.table-wrap.scrolls + .cue { display: block; }
"""

CUE_SCRIPT = """
(function () {
  function mark() {
    document.querySelectorAll(".table-wrap").forEach(function (box) {
      box.classList.toggle("scrolls", box.scrollWidth > box.clientWidth + 1);
    });
  }
  mark();
  window.addEventListener("resize", mark);
})();
"""
CUE = '<p class="cue">\u21c6 scroll sideways inside the box for more</p>'


def _inline(text: str) -> str:
    """Escaped ``text`` with the document's inline marks as HTML."""
    out, last = [], 0
    for match in INLINE.finditer(text):
        out.append(html.escape(text[last : match.start()]))
        code, bold = match.groups()
        out.append(f"<code>{html.escape(code)}</code>" if code is not None
                   else f"<strong>{html.escape(bold)}</strong>")  # fmt: skip
        last = match.end()
    out.append(html.escape(text[last:]))
    return "".join(out)


def _table(t: Table) -> str:
    align = t.alignment()

    def cells(tag: str, row) -> str:
        return "".join(f'<{tag} class="{a}">{_inline(c)}</{tag}>'
                       for c, a in zip(row, align, strict=True))  # fmt: skip

    rows = "".join(f"<tr>{cells('td', row)}</tr>" for row in t.rows)
    return (
        f'<div class="table-wrap"><table><thead><tr>{cells("th", t.header)}</tr></thead>'
        f"<tbody>{rows}</tbody></table></div>{CUE}"
    )


def _image(block: Image, png: bytes) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure id="{block.name}"><div class="figure-wrap"><img alt="'
            f'{html.escape(block.title)}" src="data:image/png;base64,{data}"></div>{CUE}'
            f"<figcaption><strong>{html.escape(block.title)}</strong>. "
            f"{_inline(block.caption)}</figcaption></figure>")  # fmt: skip


def render_html(blocks: list[Block], images: dict[str, bytes]) -> str:
    """The whole report.html text; ``images`` maps each :class:`Image` block's name to PNG."""
    title = next((b.text for b in blocks if isinstance(b, Heading) and b.level == 1), "report")
    sections = [b for b in blocks if isinstance(b, Heading) and b.level == 2]
    nav = "".join(f'<a href="#{b.anchor}">{html.escape(b.text)}</a>' for b in sections)
    body = []
    for block in blocks:
        if isinstance(block, Heading):
            level = block.level
            body.append(f'<h{level} id="{block.anchor}">{_inline(block.text)}</h{level}>')
            if block.level == 1 and nav:
                body.append(f"<nav>{nav}</nav>")
        elif isinstance(block, Paragraph):
            body.append(f"<p>{_inline(block.text)}</p>")
        elif isinstance(block, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in block.items) + "</ul>")
        elif isinstance(block, Table):
            body.append(_table(block))
        elif isinstance(block, Image):
            body.append(_image(block, images[block.name]))
        elif isinstance(block, Animation):
            body.append(player_html(block.payload))
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}{PLAYER_CSS}</style>\n</head>\n"
        "<body>\n" + "\n".join(body) + f"\n<script>{CUE_SCRIPT}</script>\n</body>\n</html>\n"
    )
