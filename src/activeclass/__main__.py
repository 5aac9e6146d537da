"""``python -m activeclass`` runs the command-line interface."""

from activeclass.cli import main

raise SystemExit(main())
