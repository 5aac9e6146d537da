"""The old spellings of the vocabulary work for one release, with a warning naming the new one."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import activeclass as ac
from activeclass._deprecation import REMOVED_IN, UNSET, renamed
from activeclass.utils import check_observation_model, check_policy


def _problem() -> ac.Problem:
    return ac.Problem([[[0.9, 0.2], [0.1, 0.8]], [[0.6, 0.3], [0.4, 0.7]], [[0.5, 0.5]] * 2])


def test_evaluate_old_keywords_warn_and_give_the_same_table():
    p = _problem()
    new = ac.evaluate(p, ["random", "ig-adaptive"], max_views=2, n_episodes=7, rng=3)
    with pytest.warns(FutureWarning) as rec:
        old = ac.evaluate(p, ["random", "ig-adaptive"], n_views=2, n_episodes=7, seed=3)
    texts = [str(w.message) for w in rec]
    assert any("evaluate(n_views=...)" in t and "use max_views=" in t for t in texts), texts
    assert any("evaluate(seed=...)" in t and "use rng=" in t for t in texts), texts
    assert all(REMOVED_IN in str(w.message) for w in rec)
    assert rec[0].filename == __file__  # points at the caller's line, not ours
    pd.testing.assert_frame_equal(new, old)


def test_both_spellings_at_once_are_refused():
    p = _problem()
    with pytest.raises(ac.InvalidArgument, match="give max_views= only"):
        ac.evaluate(p, "random", max_views=1, n_views=2)
    with pytest.raises(ac.InvalidArgument, match="give rng= only"):
        ac.evaluate(p, "random", max_views=1, rng=np.random.default_rng(0), seed=1)
    with pytest.raises(ac.InvalidArgument, match="give rng= only"):
        ac.evaluate(p, "random", max_views=1, rng=2, seed=1)


def test_renamed_tells_unset_from_none():
    assert renamed("f", "old", "new", UNSET, 5, None) == 5
    with pytest.warns(FutureWarning):
        assert renamed("f", "old", "new", None, None, None) is None  # None given on purpose


def test_rng_may_be_a_generator_drawn_from_once():
    p = _problem()
    a = ac.evaluate(p, "random", max_views=2, n_episodes=4, rng=np.random.default_rng(9))
    b = ac.evaluate(p, "random", max_views=2, n_episodes=4, rng=np.random.default_rng(9))
    pd.testing.assert_frame_equal(a, b)
    root = int(np.random.default_rng(9).integers(2**63))
    assert a.attrs["seed"] == root  # the run records the root seed it used
    pd.testing.assert_frame_equal(a, ac.evaluate(p, "random", max_views=2, n_episodes=4, rng=root))


def test_simulate_and_episode_old_spellings():
    p = _problem()
    with pytest.warns(FutureWarning, match=r"simulate\(n_views=\.\.\.\)"):
        ep = ac.simulate(p, "ig-adaptive", hypothesis=0, n_views=2, rng=np.random.default_rng(0))
    assert ep.n_taken == 2
    with pytest.warns(FutureWarning, match=r"Episode\.n_views is deprecated.*Episode\.n_taken"):
        assert ep.n_views == 2


def test_checkers_old_spellings():
    p = _problem()
    with pytest.warns(FutureWarning) as rec:
        report = check_policy("ig-adaptive", p, n_views=2, seed=1)
    assert {str(w.message).split(" is ")[0] for w in rec} == {
        "check_policy(n_views=...)",
        "check_policy(seed=...)",
    }
    assert str(report) == str(check_policy("ig-adaptive", p, max_views=2, rng=1))
    with pytest.warns(FutureWarning, match=r"check_observation_model\(seed=\.\.\.\)"):
        check_observation_model(p.model, seed=0)


def test_cli_old_flag_warns_on_stderr_and_works(tmp_path, capsys):
    from activeclass import cli

    assert cli.main(["demo", "--views", "1"]) == 0
    captured = capsys.readouterr()
    assert "--views is deprecated" in captured.err and "use --max-views" in captured.err
    assert cli.main(["demo", "--max-views", "1"]) == 0
    assert capsys.readouterr().out == captured.out
    text = cli.build_parser().parse_args(["evaluate", "x", "--out", "o", "--views", "3"])
    assert text.max_views == 3


def test_multiview_tau_flag_is_the_old_temper(capsys):
    import argparse

    from activeclass.experiments.multiview import config as mvcfg

    parser = argparse.ArgumentParser()
    mvcfg.add_arguments(parser, mvcfg.preset_defaults())
    assert "--tau" not in parser.format_help()  # hidden: the help shows the current spelling
    args = parser.parse_args(["--tau", "0.5"])
    assert "--tau is deprecated" in capsys.readouterr().err
    assert mvcfg.config_from_args(args).temper == 0.5
