"""The comparison report as one web page: ``index.html`` beside the tables and figures.

The page holds what ``scorecard.md`` says — the run's conditions, the notes of
an incomplete report, the scorecard table (units in its headers) and the
warnings — and the report's figures by relative links.  It is self-contained:
its style is inline, it runs no script and fetches nothing from the network,
so the folder can be opened from a disk, mailed or served as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from html import escape
from pathlib import Path
from urllib.parse import quote

from suspension.output_files import whole_file
from suspension.tables import Table

#: The page's look: inline, so that the page needs nothing else.
STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1500px;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.3em; }
p.conditions { color: #444; }
p.incomplete { background: #fde7e7; border-left: 4px solid #c00; padding: 0.4em 0.8em; }
table.scorecard { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
table.scorecard th, table.scorecard td { border: 1px solid #ccc; padding: 0.25em 0.5em; }
table.scorecard th { background: #f0f0f0; }
table.scorecard td { text-align: right; font-variant-numeric: tabular-nums; }
table.scorecard td:first-child { text-align: left; font-weight: 600; }
ul.warnings li { color: #8a4b00; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.9em; }
"""


def caption(name: str, reference: str | None = "passive") -> str:
    """What the figure ``name`` of a report shows, against ``reference`` (None: the
    run has no reference controller); "" for a figure it does not know."""
    if name == "comparison.png":
        behind = f", {reference} in grey behind it" if reference else ""
        return (
            f"One row per controller{behind}: the weighted seat acceleration over the "
            "whole run and, zoomed, with the rear suspension travel and the actuator "
            "forces; the distribution of the dynamic tyre load over the static load; the "
            "spectrum of the weighted seat acceleration."
        )
    if name == "scorecard.png":
        if reference:
            return f"The main scores of every controller, relative to {reference}."
        return "The main scores of every controller."
    return ""


def scorecard_html(table: Table) -> str:
    """The scorecard :class:`~suspension.tables.Table` as an HTML table, one row per
    controller, with the class the page's style gives it."""
    return table.html().replace("<table>", '<table class="scorecard">', 1)


def page(
    table: Table,
    title: str = "",
    conditions: Sequence[str] = (),
    notes: Sequence[str] = (),
    warnings: Sequence[str] = (),
    figures: Sequence[str] = (),
    reference: str | None = "passive",
) -> str:
    """The text of ``index.html``.

    Parameters
    ----------
    table
        The scorecard, units in its headers.
    title
        The run's line (scenario, road, duration), the page's heading.
    conditions
        Further lines on how the run was made (the part left out of the scores).
    notes
        What makes the report incomplete, each shown as a marked paragraph.
    warnings
        Scores no real truck would see, as in ``scorecard.md``.
    figures
        File names of the figures beside the page, linked relatively.
    reference
        The controller the figures compare against, named in their captions (None:
        the run has none).
    """
    heading = title or "controller comparison"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{escape(heading)}</title>",
        f"<style>{STYLE}</style>",
        "</head>",
        "<body>",
        f"<h1>{escape(heading)}</h1>",
    ]
    parts += [f'<p class="conditions">{escape(line)}</p>' for line in conditions]
    parts += [f'<p class="incomplete">{escape(note)}</p>' for note in notes]
    parts.append(scorecard_html(table))
    if warnings:
        items = "".join(f"<li>{escape(w)}</li>" for w in warnings)
        parts.append(f'<ul class="warnings">{items}</ul>')
    for name in figures:
        text = caption(name, reference)
        parts.append(
            f'<figure><img src="{escape(quote(name))}" alt="{escape(name)}">'
            + (f"<figcaption>{escape(text)}</figcaption>" if text else "")
            + "</figure>"
        )
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def write_page(path: str | Path, *args, **kwargs) -> Path:
    """Write :func:`page` (same arguments) to ``path`` whole or not at all."""
    path = Path(path)
    with whole_file(path) as partial:
        Path(partial).write_text(page(*args, **kwargs), encoding="utf-8")
    return path
