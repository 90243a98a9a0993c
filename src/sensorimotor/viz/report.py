"""A self-contained HTML report: one section per skill, pictures beside the figures.

Each skill's demo builds a :class:`Section` (pictures written into the report folder,
the figures it measured on the spot next to the paper's) and :func:`write_report` puts
the sections into ``index.html``. No JavaScript, no external assets: the folder can be
zipped and opened anywhere.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Figure", "Metric", "Section", "write_report"]


@dataclass(frozen=True)
class Figure:
    """A picture in the report folder."""

    path: str  # file name relative to the report folder
    caption: str


@dataclass(frozen=True)
class Metric:
    """One measured figure, with the paper's figure and the target beside it."""

    name: str
    ours: str  # measured now, formatted with its unit
    paper: str = ""  # the paper's reported figure, or "" where it reports none
    target: str = ""  # this toolkit's target, or ""
    passed: bool | None = None  # whether ``ours`` meets ``target``; None where no target


@dataclass(frozen=True)
class Section:
    """One skill's part of the report."""

    title: str
    summary: str  # one paragraph of plain text: what was run, on what
    figures: Sequence[Figure] = field(default_factory=tuple)
    metrics: Sequence[Metric] = field(default_factory=tuple)
    notes: Sequence[str] = field(default_factory=tuple)  # plain-text remarks
    seconds: float = 0.0  # how long the section took to run


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 70rem; margin: 2rem auto;
       padding: 0 1rem; color: #222; }
h1 { border-bottom: 2px solid #444; }
h2 { margin-top: 2.5rem; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: 1rem 0; }
td, th { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: left; }
th { background: #f0f0f0; }
td.pass { background: #e3f6e3; } td.fail { background: #fbe3e3; }
figure { display: inline-block; margin: 0.5rem; vertical-align: top; max-width: 32rem; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9rem; color: #555; }
.toc li { margin: 0.2rem 0; }
"""


def _metrics_table(metrics: Sequence[Metric]) -> str:
    if not metrics:
        return ""
    rows = ["<tr><th>figure</th><th>measured now</th><th>paper</th><th>target</th></tr>"]
    for m in metrics:
        cls = "" if m.passed is None else (' class="pass"' if m.passed else ' class="fail"')
        rows.append(
            f"<tr><td>{html.escape(m.name)}</td><td{cls}>{html.escape(m.ours)}</td>"
            f"<td>{html.escape(m.paper)}</td><td>{html.escape(m.target)}</td></tr>"
        )
    return "<table>" + "".join(rows) + "</table>"


def _anchor(title: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in title.lower()).strip("-")


def write_report(sections: Sequence[Section], out_dir: Path,
                 title: str = "sensorimotor demo") -> Path:
    """Write ``out_dir/index.html`` holding ``sections``; return its path.

    The figures' files must already be in ``out_dir``; a missing one is an error, so a
    report never shows a broken picture.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>"]
    parts.append("<ul class='toc'>" + "".join(
        f"<li><a href='#{_anchor(s.title)}'>{html.escape(s.title)}</a> "
        f"({s.seconds:.1f} s)</li>" for s in sections) + "</ul>")
    for s in sections:
        parts.append(f"<h2 id='{_anchor(s.title)}'>{html.escape(s.title)}</h2>")
        parts.append(f"<p>{html.escape(s.summary)}</p>")
        parts.append(_metrics_table(s.metrics))
        for fig in s.figures:
            if not (out_dir / fig.path).is_file():
                raise FileNotFoundError(f"report figure {fig.path!r} is not in {out_dir}")
            parts.append(f"<figure><img src='{html.escape(fig.path)}' alt=''>"
                         f"<figcaption>{html.escape(fig.caption)}</figcaption></figure>")
        if s.notes:
            parts.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in s.notes)
                         + "</ul>")
    parts.append("</body></html>")
    index = out_dir / "index.html"
    index.write_text("\n".join(parts), encoding="utf-8")
    return index
