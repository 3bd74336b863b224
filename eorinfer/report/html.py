"""Self-contained HTML and Markdown reports from sections of text, tables and figures.

A report is a list of :class:`Section`; each holds blocks: :class:`Text`, :class:`Table`,
:class:`FigureRef` (a PNG file in the run folder) and :class:`Code` (preformatted text, e.g.
the resolved configuration). :func:`render_html` embeds every figure as a base64 PNG data URI,
so ``report.html`` reads offline and can be mailed as one file; :func:`render_markdown` links
the same figures by relative path (``report.md`` lives next to them). Nothing here imports
matplotlib: figures are made elsewhere in :mod:`eorinfer.report`.
"""

from __future__ import annotations

import base64
import html
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eorinfer.utils.io import atomic_write_text

__all__ = ["Text", "Table", "FigureRef", "Code", "Section", "render_html", "render_markdown",
           "write_report", "figure_files"]


@dataclass(frozen=True)
class Text:
    """A paragraph of plain text (no markup)."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table: column names and rows of cells (numbers are formatted with ``fmt``)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""
    fmt: str = "{:.4g}"

    def cell(self, value: Any) -> str:
        """Text of one cell."""
        if isinstance(value, bool) or value is None:
            return "" if value is None else str(value)
        if isinstance(value, int):
            return str(value)
        if isinstance(value, float):
            return self.fmt.format(value)
        return str(value)


@dataclass(frozen=True)
class FigureRef:
    """A PNG figure, by path relative to the report folder.

    Attributes
    ----------
    key : str
        Stable identifier (used as the HTML ``id`` and checked by tests).
    path : str
        PNG file relative to the report folder.
    caption : str
    """

    key: str
    path: str
    caption: str = ""


@dataclass(frozen=True)
class Code:
    """Preformatted text (configuration, versions)."""

    text: str
    language: str = ""


@dataclass(frozen=True)
class Section:
    """A titled section of blocks."""

    title: str
    blocks: tuple[Text | Table | FigureRef | Code, ...] = field(default_factory=tuple)


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 64em; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #bbb; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.6em; text-align: right; }
th { background: #eee; } td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
.missing { color: #a00; }
"""


def _slug(text: str) -> str:
    return "".join(c.lower() if c.isalnum() else "-" for c in text).strip("-")


def _html_block(block: Text | Table | FigureRef | Code, base_dir: Path) -> str:
    if isinstance(block, Text):
        return f"<p>{html.escape(block.text)}</p>"
    if isinstance(block, Code):
        return f"<pre>{html.escape(block.text)}</pre>"
    if isinstance(block, Table):
        head = "".join(f"<th>{html.escape(c)}</th>" for c in block.columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(block.cell(v))}</td>" for v in row)
                       + "</tr>" for row in block.rows)
        cap = f"<caption>{html.escape(block.caption)}</caption>" if block.caption else ""
        return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    if isinstance(block, FigureRef):
        png = base_dir / block.path
        cap = f"<figcaption>{html.escape(block.caption)}</figcaption>"
        if not png.is_file():
            return (f'<figure id="fig-{html.escape(block.key)}"><p class="missing">figure '
                    f"missing: {html.escape(block.path)}</p>{cap}</figure>")
        data = base64.b64encode(png.read_bytes()).decode("ascii")
        return (f'<figure id="fig-{html.escape(block.key)}"><img alt="{html.escape(block.key)}" '
                f'src="data:image/png;base64,{data}">{cap}</figure>')
    raise TypeError(f"unknown report block {type(block).__name__}")


def render_html(title: str, sections: Sequence[Section],
                base_dir: str | os.PathLike[str]) -> str:
    """The report as one self-contained HTML page (figures embedded as base64 PNG).

    Parameters
    ----------
    title : str
    sections : sequence of Section
    base_dir : path
        Folder that figure paths are relative to.

    Returns
    -------
    str
    """
    base = Path(base_dir)
    toc = "".join(f'<li><a href="#{_slug(s.title)}">{html.escape(s.title)}</a></li>'
                  for s in sections)
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1><ul>{toc}</ul>"]
    for s in sections:
        parts.append(f'<h2 id="{_slug(s.title)}">{html.escape(s.title)}</h2>')
        parts.extend(_html_block(b, base) for b in s.blocks)
    parts.append("</body></html>")
    return "\n".join(parts)


def _md_block(block: Text | Table | FigureRef | Code) -> str:
    if isinstance(block, Text):
        return block.text
    if isinstance(block, Code):
        return f"```{block.language}\n{block.text.rstrip()}\n```"
    if isinstance(block, Table):
        def esc(s: str) -> str:
            return s.replace("|", "\\|")
        lines = ["| " + " | ".join(esc(c) for c in block.columns) + " |",
                 "|" + "|".join("---" for _ in block.columns) + "|"]
        lines += ["| " + " | ".join(esc(block.cell(v)) for v in row) + " |" for row in block.rows]
        if block.caption:
            lines = [f"*{block.caption}*", ""] + lines
        return "\n".join(lines)
    if isinstance(block, FigureRef):
        return f"![{block.key}]({block.path})\n\n*{block.caption}*" if block.caption else \
            f"![{block.key}]({block.path})"
    raise TypeError(f"unknown report block {type(block).__name__}")


def render_markdown(title: str, sections: Sequence[Section]) -> str:
    """The report as Markdown, figures linked by relative path.

    Parameters
    ----------
    title : str
    sections : sequence of Section

    Returns
    -------
    str
    """
    parts = [f"# {title}"]
    for s in sections:
        parts.append(f"## {s.title}")
        parts.extend(_md_block(b) for b in s.blocks)
    return "\n\n".join(parts) + "\n"


def figure_files(sections: Sequence[Section]) -> dict[str, str]:
    """Figure key -> relative path, for every figure of the report."""
    return {b.key: b.path for s in sections for b in s.blocks if isinstance(b, FigureRef)}


def write_report(outdir: str | os.PathLike[str], title: str, sections: Sequence[Section],
                 stem: str = "report") -> tuple[Path, Path]:
    """Write ``<stem>.html`` and ``<stem>.md`` atomically into ``outdir``.

    Parameters
    ----------
    outdir : path
        Report folder; figure paths are relative to it.
    title : str
    sections : sequence of Section
    stem : str
        File name without suffix.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The HTML and Markdown files.
    """
    out = Path(outdir)
    h = atomic_write_text(out / f"{stem}.html", render_html(title, sections, out))
    m = atomic_write_text(out / f"{stem}.md", render_markdown(title, sections))
    return h, m
