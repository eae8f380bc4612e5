"""The report's blocks: small typed objects that render themselves as Markdown and as HTML.

A report is a list of blocks in reading order (:func:`tsa_topp.analysis.report.sections.blocks`);
:func:`render_markdown` joins their Markdown, :func:`tsa_topp.analysis.report.writer.render_html`
their HTML. A figure is placed by its :class:`~.outline.Section` (:func:`figure_blocks`), never by
matching a title string, and :func:`unplaced` names any figure no section took.
"""
from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence, Union

from .outline import Section

__all__ = ["Heading", "Paragraph", "Table", "Bullets", "Figure", "Block", "FigureFile", "render_markdown",
           "figure_blocks", "unplaced"]

_e = html.escape


@dataclass(frozen=True)
class Heading:
    """A heading of ``level`` (1: the title, 2: a section, 3: a subsection)."""

    level: int
    text: str

    def markdown(self) -> str:
        return "#" * self.level + " " + self.text

    def html(self, figdir: Path) -> str:
        return f"<h{self.level}>{_e(self.text)}</h{self.level}>"


@dataclass(frozen=True)
class Paragraph:
    """One paragraph of prose."""

    text: str

    def markdown(self) -> str:
        return self.text

    def html(self, figdir: Path) -> str:
        return f"<p>{_e(self.text)}</p>"


@dataclass(frozen=True)
class Table:
    """A table: ``headers`` (with units) and rows of already formatted cells."""

    headers: Sequence[str]
    rows: Sequence[Sequence[str]]

    def markdown(self) -> str:
        out = ["| " + " | ".join(self.headers) + " |", "|" + "---|" * len(self.headers)]
        out += ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in self.rows]
        return "\n".join(out)

    def html(self, figdir: Path) -> str:
        head = "".join(f"<th>{_e(h)}</th>" for h in self.headers)
        rows = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in self.rows)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"


@dataclass(frozen=True)
class Bullets:
    """A bulleted list."""

    items: Sequence[str]

    def markdown(self) -> str:
        return "\n".join(f"- {item}" for item in self.items)

    def html(self, figdir: Path) -> str:
        return "<ul>" + "".join(f"<li>{_e(i)}</li>" for i in self.items) + "</ul>"


@dataclass(frozen=True)
class Figure:
    """A figure: its PNG file (relative to the report directory) and caption."""

    png: str
    caption: str

    def markdown(self) -> str:
        return f"![{self.caption}]({self.png})\n\n*{self.caption}*"

    def html(self, figdir: Path) -> str:
        data = base64.b64encode((figdir / self.png).read_bytes()).decode("ascii")
        return (f'<figure><img alt="{_e(self.caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_e(self.caption)}</figcaption></figure>")


Block = Union[Heading, Paragraph, Table, Bullets, Figure]


@dataclass(frozen=True)
class FigureFile:
    """A drawn figure as the report directory holds it (``results.json`` meta.figures[stem]).

    Attributes
    ----------
    stem : str — file name without extension
    png, svg : str — file names in the report directory
    caption : str
    section : Section — the section the figure belongs to
    """

    stem: str
    png: str
    svg: str
    caption: str
    section: Section

    def to_json(self) -> dict[str, str]:
        return {"png": self.png, "svg": self.svg, "caption": self.caption, "section": self.section.name}

    @classmethod
    def from_json(cls, stem: str, record: Mapping[str, str]) -> "FigureFile":
        """The figure of a results.json record; a section name the report does not know is an error
        (KeyError naming it), never a figure silently left out."""
        return cls(stem, record["png"], record["svg"], record["caption"], Section[record["section"]])


def render_markdown(blocks: Sequence[Block]) -> str:
    """The blocks as GitHub-flavoured Markdown."""
    return "".join(b.markdown() + "\n\n" for b in blocks)[:-1] if blocks else ""


def figure_blocks(figures: Sequence[FigureFile], section: Section) -> list[Block]:
    """The figures of ``section``, in their drawing order."""
    return [Figure(f.png, f"{f.caption} ({f.png}, {f.svg})") for f in figures if f.section is section]


def unplaced(figures: Sequence[FigureFile], placed: Sequence[Block]) -> list[str]:
    """Stems of the figures that no block of ``placed`` shows."""
    shown = {b.png for b in placed if isinstance(b, Figure)}
    return [f.stem for f in figures if f.png not in shown]
