"""report.md: the report's blocks as GitHub-flavoured Markdown, images as files in plots/."""

from __future__ import annotations

from dancebench.report.document import Animation, Block, Bullets, Heading, Image, Paragraph, Table

PLOTS_DIR = "plots"


def _cell(text: str) -> str:
    # A pipe would end the cell; a newline would end the table.
    return text.replace("|", "\\|").replace("\n", " ")


def _table(t: Table) -> str:
    rule = {"l": ":---", "r": "---:"}
    lines = ["| " + " | ".join(_cell(h) for h in t.header) + " |",
             "| " + " | ".join(rule[a] for a in t.alignment()) + " |"]  # fmt: skip
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in t.rows]
    return "\n".join(lines)


def render_markdown(blocks: list[Block]) -> str:
    """The whole report.md text."""
    out = []
    for block in blocks:
        if isinstance(block, Heading):
            out.append("#" * block.level + " " + block.text)
        elif isinstance(block, Paragraph):
            out.append(block.text)
        elif isinstance(block, Bullets):
            out.append("\n".join(f"- {item}" for item in block.items))
        elif isinstance(block, Table):
            out.append(_table(block))
        elif isinstance(block, Animation):
            out.append("*The animated view of the robot dancing is in report.html; "
                       "`dancebench video RUN_DIR` renders it as an MP4.*")
        elif isinstance(block, Image):
            out.append(f"![{block.title}]({PLOTS_DIR}/{block.name}.png)\n\n*{block.caption}*")
    return "\n\n".join(out) + "\n"
