"""``--help`` with the options under headed sections (click lists them as one block).

A command declares its sections as ``(title, [parameter names])``; options named in no
section are listed last under "Other options" (``--help`` itself). Used as
``@click.command(..., cls=SectionedCommand, sections=...)``.
"""

from __future__ import annotations

from typing import Any, Sequence

import click

__all__ = ["SectionedCommand"]

#: click's widest first column; longer option names put their help on the next line
_COL_MAX = 30


class SectionedCommand(click.Command):
    """A :class:`click.Command` whose help lists its options section by section.

    Parameters
    ----------
    sections : sequence of (str, sequence of str)
        Section title and the parameter names (the Python names click gives the
        options, e.g. ``json_file`` for ``--json``) in the order they are shown.
    """

    def __init__(self, *args: Any, sections: Sequence[tuple[str, Sequence[str]]] = (),
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.sections = [(title, list(names)) for title, names in sections]
        known = {p.name for p in self.params}
        unknown = [n for _, names in self.sections for n in names if n not in known]
        if unknown:
            raise ValueError(f"{self.name}: sections name unknown parameters {unknown}")

    def format_options(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        records = {p.name: p.get_help_record(ctx) for p in self.get_params(ctx)
                   if isinstance(p, click.Option)}
        records = {name: rec for name, rec in records.items() if rec}
        placed = {n for _, names in self.sections for n in names}
        groups = [(title, [records[n] for n in names if n in records])
                  for title, names in self.sections]
        groups.append(("Other options", [r for n, r in records.items() if n not in placed]))
        # one first column for every section (click sizes each list on its own)
        width = min(max((len(term) for term, _ in records.values()), default=0), _COL_MAX)
        for title, rows in groups:
            if rows:
                with formatter.section(title):
                    formatter.write_dl([(term.ljust(width), text) for term, text in rows],
                                       col_max=_COL_MAX)
