"""``python -m activeclass.sweep ...`` is ``activeclass sweep ...``."""

from __future__ import annotations

import sys

from activeclass.sweep.cli import main

if __name__ == "__main__":
    sys.exit(main(["sweep", *sys.argv[1:]]))
