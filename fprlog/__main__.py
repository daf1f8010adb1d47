"""``python -m fprlog`` runs the CLI."""

from fprlog.cli import main

main()
