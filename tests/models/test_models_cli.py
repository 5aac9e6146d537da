"""``activeclass models mc-check`` on tiny settings."""

from __future__ import annotations

import json

import pytest

from activeclass.models.cli import main


def test_mc_check_prints_agreement(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["models", "mc-check", "--n-models", "4", "--batch", "4", "--n-samples", "64"]) == 0
    res = json.loads(capsys.readouterr().out)
    for est in ("posterior", "pointwise"):
        r = res[est]
        assert r["comparisons"] > 0 and 0.9 <= r["within_3se"] <= 1.0
        assert r["mean_se_nats"] > 0
    assert res["posterior"]["mean_se_nats"] < res["pointwise"]["mean_se_nats"]
