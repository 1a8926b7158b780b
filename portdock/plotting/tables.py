"""Result tables as HTML that the book renders at the column width."""

from __future__ import annotations

__all__ = ["html_table"]


def html_table(rows, header, caption=None, align=None, notes=None):
    """A result table as an HTML object that the book renders as a table fitting the column.

    ``rows`` are sequences of cells (strings or numbers, shown with ``str``), ``header``
    the column names. ``align`` is one letter per column, ``"l"``, ``"r"`` or ``"c"``
    (default: left for the first column, right for the others). ``caption`` goes above the
    table, ``notes`` (a string) below it in small print. Text is HTML-escaped. Returns an
    ``IPython.display.HTML``: the last expression of a cell, ``display(...)``, or
    ``glue(key, table)`` shows it; in a terminal its ``.data`` is the HTML string.
    """
    from html import escape

    from IPython.display import HTML

    header = [str(h) for h in header]
    rows = [list(r) for r in rows]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise ValueError(f"row {i} has {len(r)} cells for {len(header)} columns: {r!r}")
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or set(align) - set("lrc"):
        raise ValueError(f"align needs one of l, r, c per column ({len(header)}), got {align!r}")
    side = {"l": "left", "r": "right", "c": "center"}
    style = "padding:0.15em 0.5em;"

    def cells(values, tag):
        return "".join(f'<{tag} style="{style}text-align:{side[a]}">{escape(str(v))}</{tag}>'
                       for v, a in zip(values, align))

    parts = ['<div style="overflow-x:auto;max-width:100%">',
             '<table class="portdock-table" style="border-collapse:collapse;font-size:0.9em">']
    if caption:
        parts.append(f'<caption style="caption-side:top;text-align:left">{escape(caption)}</caption>')
    parts.append(f"<thead><tr>{cells(header, 'th')}</tr></thead><tbody>")
    parts += [f"<tr>{cells(r, 'td')}</tr>" for r in rows]
    parts.append("</tbody></table>")
    if notes:
        parts.append(f'<p style="font-size:0.85em;margin-top:0.3em">{escape(notes)}</p>')
    parts.append("</div>")
    return HTML("".join(parts))
