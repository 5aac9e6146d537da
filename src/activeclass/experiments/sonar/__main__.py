"""``python -m activeclass.experiments.sonar [options]``: the same as ``activeclass reproduce sonar``."""

from activeclass.experiments.runner import main

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main(name="sonar"))
