"""``python -m mrta`` runs the command line."""

from mrta.cli import _entry

_entry()
