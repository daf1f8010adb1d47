"""The jinja2 environment of the HTML and Markdown reports, over ``fprlog/report/templates``
(autoescape for HTML; the ``md`` filter escapes a Markdown table cell)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jinja2

__all__ = ["template_environment"]

_TEMPLATES = Path(__file__).with_name("templates")


def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def template_environment(autoescape: bool) -> jinja2.Environment:
    """The jinja2 environment over ``fprlog/report/templates`` (autoescape for HTML)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
                             autoescape=autoescape, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["md"] = _md_cell
    return env
