"""The report as a list of plain blocks, written once and rendered twice (Markdown and HTML).

Text may carry two inline marks, the common subset of Markdown both renderers understand:
```code``` spans and ``**bold**``. Everything else is literal text.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Heading:
    level: int  #: 1 = the title
    text: str

    @property
    def anchor(self) -> str:
        return slug(self.text)


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    #: per column "l" or "r" (numbers right-aligned); default: first left, the rest right
    align: str | None = None

    def alignment(self) -> str:
        return self.align or "l" + "r" * (len(self.header) - 1)


@dataclass(frozen=True)
class Image:
    name: str  #: plot name: plots/<name>.png next to report.md, a data URI in report.html
    title: str
    caption: str


@dataclass(frozen=True)
class Animation:
    """The animated 3-D view (:mod:`dancebench.report.player`); report.md says where it is."""

    payload: dict  #: :func:`dancebench.report.animation.payload`


Block = Heading | Paragraph | Bullets | Table | Image | Animation

INLINE = re.compile(r"`([^`]+)`|\*\*([^*]+)\*\*")


def slug(text: str) -> str:
    """An HTML anchor for a heading: lower case, words joined by '-'."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def table(header, rows, align: str | None = None) -> Table:
    """A :class:`Table` from any sequences (cells become strings)."""
    return Table(tuple(map(str, header)), tuple(tuple(map(str, r)) for r in rows), align)
