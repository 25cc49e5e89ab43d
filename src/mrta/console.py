"""The ``mrta`` console script.

It imports the command line only inside :func:`main`, so that Ctrl-C while
Python is still loading mrta's modules (numpy, numba, matplotlib take a
second or more) ends with one line and exit code 130, not a traceback.
``import mrta`` itself loads nothing heavy (names are loaded on first use).

It also tells the command line when the process started, so that a
command's ``--time-limit`` can count the start-up (Python, imports, reading
the input) as the user sees it.
"""

from __future__ import annotations

import os
import sys
import time

#: A process older than this when ``main`` runs was not started to run mrta.
STARTUP_MAX_S = 30.0


def process_start() -> float:
    """The ``time.perf_counter()`` value at which this process started.

    Read from ``/proc/self/stat`` (Linux, to 1/100 s); elsewhere, or when it
    cannot be read, or when the process is older than :data:`STARTUP_MAX_S`
    (mrta called from a long-running program), it is now.
    """
    now = time.perf_counter()
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - int(fields[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - age if 0.0 <= age <= STARTUP_MAX_S else now


def main() -> None:
    """Run ``mrta`` with the process's arguments and exit with its exit code."""
    started = process_start()
    try:
        from mrta.cli import main as cli_main
    except KeyboardInterrupt:
        print("mrta: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(cli_main(started=started))
