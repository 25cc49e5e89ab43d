"""``python -m mrta`` runs the command line."""

from mrta.console import main

main()
