"""``python -m activeclass.experiments.polyhedra [options]``: the same as ``activeclass reproduce polyhedra``."""

from activeclass.experiments.runner import main

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(name="polyhedra"))
