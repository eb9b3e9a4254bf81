"""HTML rendering: jinja2 templates (report/templates/) filled with tables and inlined images.

Pages are self-contained: images are data URIs, CSS is inline, no script, and a Content-Security-Policy
forbids every fetch but data: images, so a report opens offline and never calls out.
"""

from __future__ import annotations

import base64
from pathlib import Path

import jinja2
import pandas as pd
from markupsafe import Markup, escape

TEMPLATES = Path(__file__).resolve().parent / "templates"
_ENV = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), autoescape=jinja2.select_autoescape(["j2"]),
                          undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)


def data_uri(png_path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(Path(png_path).read_bytes()).decode("ascii")


def table_html(df: pd.DataFrame, *, digits: int = 4, left=(), wrap=()) -> str:
    """A DataFrame as an HTML table, numbers to `digits` significant digits, text columns left-aligned
    (`left`); the columns of `wrap` (long text) wrap within their cell."""
    def fmt(x):
        if isinstance(x, float):
            if x != x:
                return "&ndash;"
            return f"{x:.{digits}g}"
        return escape(str(x))

    head = "".join(f'<th class="l">{escape(c)}</th>' if c in left else f"<th>{escape(c)}</th>"
                   for c in df.columns)
    rows = []
    for rec in df.itertuples(index=False):
        cells = "".join(f'<td class="{_cls(c, left, wrap)}">{fmt(v)}</td>' if c in left or c in wrap
                        else f"<td>{fmt(v)}</td>" for c, v in zip(df.columns, rec))
        rows.append(f"<tr>{cells}</tr>")
    return Markup(f"<table><tr>{head}</tr>{''.join(rows)}</table>")


def _cls(column, left, wrap) -> str:
    return " ".join(k for k, on in (("l", column in left), ("w", column in wrap)) if on)


def render(template: str, **context) -> str:
    return _ENV.get_template(template).render(**context)
