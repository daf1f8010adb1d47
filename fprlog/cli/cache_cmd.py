"""``fprlog cache``: where fprlog keeps its compiled kernels, and clearing them."""

from __future__ import annotations

import shutil

import click

__all__ = ["cache"]


def _contents(path) -> str:
    files = [p for p in path.rglob("*") if p.is_file()] if path.is_dir() else []
    size = sum(p.stat().st_size for p in files)
    return f"{len(files)} file{'' if len(files) == 1 else 's'}, {size / 1e6:.1f} MB"


@click.command("cache")
@click.option("--clear", is_flag=True,
              help="Delete the compiled kernels (the next run compiles them again, ~10 s).")
def cache(clear: bool) -> None:
    """Show the folder of fprlog's compiled numba kernels (FPRLOG_CACHE_DIR, else
    XDG_CACHE_HOME/fprlog, else ~/.cache/fprlog) and what it holds, or clear it."""
    from fprlog.jit import cache_dir

    folder = cache_dir()
    held = _contents(folder)
    if clear:
        if folder.exists():
            shutil.rmtree(folder)
        click.echo(f"cleared {folder} ({held})")
        return
    empty = held.startswith("0 files")
    click.echo(f"{folder} ({'empty: the next run compiles (~10 s)' if empty else held})")
