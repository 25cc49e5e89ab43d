"""The ``mrta`` console script.

It imports the command line only inside :func:`main`, so that Ctrl-C while
Python is still loading mrta's modules (numpy, numba, matplotlib take a
second or more) ends with one line and exit code 130, not a traceback.
``import mrta`` itself loads nothing heavy (names are loaded on first use).
"""

from __future__ import annotations

import sys


def main() -> None:
    """Run ``mrta`` with the process's arguments and exit with its exit code."""
    try:
        from mrta.cli import main as cli_main
    except KeyboardInterrupt:
        print("mrta: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(cli_main())
