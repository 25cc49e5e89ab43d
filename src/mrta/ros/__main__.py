"""``python -m mrta.ros run|fake-robot|demo``: the same as ``mrta ros ...``."""

import sys

from mrta.cli import main

sys.exit(main(["ros", *sys.argv[1:]]))
