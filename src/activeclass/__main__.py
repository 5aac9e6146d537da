"""``python -m activeclass`` runs the command-line interface."""

from activeclass.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
