"""The Gymnasium environment and the agent wrapper."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import activeclass as ac

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from activeclass.envs import ENV_ID, ActiveClassificationEnv, GymPolicy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _problem(**kw) -> ac.Problem:
    lik = np.array(
        [
            [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]],
            [[0.9, 0.9, 0.1], [0.1, 0.1, 0.9]],
        ]
    )
    return ac.Problem(lik, costs=[0.5, 2.0], **kw)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"observe_last": True},
        {"observe_taken": True, "decide": "auto"},
        {"observe_last": True, "observe_taken": True},
    ],
)
def test_passes_gymnasium_env_checker(kwargs):
    check_env(ActiveClassificationEnv(_problem(), **kwargs), skip_render_check=True)
    check_env(ActiveClassificationEnv(**kwargs), skip_render_check=True)  # default problem


def test_registered_id_makes_the_env():
    env = gym.make(ENV_ID, problem=_problem(), max_views=2)
    obs, _info = env.reset(seed=3)
    assert obs.shape == (3,)
    np.testing.assert_allclose(obs, 1 / 3)
    env.close()


def test_rewards_are_minus_travel_cost_then_minus_loss():
    env = ActiveClassificationEnv(_problem())
    _, info = env.reset(seed=0)
    assert info["action_mask"].tolist() == [1, 1, 1, 1, 1]
    _, r, term, trunc, info = env.step(0)
    assert r == -0.5 and not term and not trunc
    assert info["action_mask"].tolist() == [0, 1, 1, 1, 1]
    h = env._hypothesis
    decision = 2 + 0  # decide hypothesis 0
    _obs, r, term, trunc, info = env.step(decision)
    assert term and not trunc
    assert r == -float(h != 0)
    assert info["hypothesis"] == h and info["forced_decision"] is False
    with pytest.raises(ac.InvalidProblem, match="reset"):
        env.step(0)


def test_masked_view_costs_a_penalty_without_observation_and_budget_terminates():
    env = ActiveClassificationEnv(_problem(), max_views=2, invalid_penalty=3.0)
    env.reset(seed=1)
    b1, *_ = env.step(1)
    b2, r, term, trunc, info = env.step(1)  # already taken
    np.testing.assert_array_equal(b1, b2)
    assert info["invalid_action"] is True
    # the budget (2 steps) is used up: the Bayes decision is charged, so the episode is over
    assert term and not trunc and info["forced_decision"] is True
    assert r == pytest.approx(-3.0 - info["loss"])


def test_auto_decide_with_a_stop_rule_terminates():
    env = ActiveClassificationEnv(
        _problem(), decide="auto", stop=ac.stopping.ExpectedLossBelow(0.6)
    )
    assert env.action_space.n == 2
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(0)
    # view 0 tells h0 from h1 with certainty, so the risk drops to at most 0.5
    assert term and not trunc and info["forced_decision"]
    assert r == pytest.approx(-0.5 - info["loss"])


def test_reset_draws_the_truth_from_the_prior():
    env = ActiveClassificationEnv(_problem(prior=[0.8, 0.1, 0.1]))
    hs = []
    for s in range(400):
        env.reset(seed=s)
        hs.append(env._hypothesis)
    assert np.mean(np.array(hs) == 0) == pytest.approx(0.8, abs=0.06)


def test_bad_arguments():
    with pytest.raises(ac.InvalidProblem, match="decide"):
        ActiveClassificationEnv(_problem(), decide="never")
    with pytest.raises(ac.InvalidProblem, match="max_views"):
        ActiveClassificationEnv(_problem(), max_views=0)
    with pytest.raises(ac.InvalidProblem, match="Problem"):
        ActiveClassificationEnv(problem="nope")
    env = ActiveClassificationEnv(_problem())
    env.reset(seed=0)
    with pytest.raises(ac.InvalidProblem, match="action"):
        env.step(9)


def test_gym_policy_runs_in_evaluate_beside_builtin_policies():
    p = _problem()

    def ig_agent(obs):
        return int(np.argmax(ac.information_gain(p, obs)))

    df = ac.evaluate(
        p, [GymPolicy(ig_agent, name="agent"), "ig-adaptive"], max_views=1, n_episodes=20
    )
    a = df[df.policy == "agent"].view.to_numpy()
    b = df[df.policy == "ig-adaptive"].view.to_numpy()
    np.testing.assert_array_equal(a, b)
    # a decide action stops the episode at once
    df = ac.evaluate(p, GymPolicy(lambda obs: 2, name="decider"), max_views=2, n_episodes=3)
    assert df.step.max() == 0


def test_example_trains_and_compares(tmp_path):
    pytest.importorskip("matplotlib")
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "train_tabular_agent.py"),
            "--episodes",
            "300",
            "--eval-episodes",
            "50",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert "q-learning: mean return" in out.stdout
    assert "ig-adaptive tau=0.4: mean return" in out.stdout
    assert (tmp_path / "rl_vs_ig.png").stat().st_size > 1000


# -- semantics RL libraries rely on (Stable-Baselines3 / sb3-contrib), tested without them ----


@pytest.mark.parametrize("decide", ["action", "auto"])
def test_budget_exhaustion_charges_the_decision_and_terminates(decide):
    # SB3's PPO/DQN bootstrap a value after a truncated step; the loss is already paid here,
    # so the step that uses the budget up must be terminal.
    p = _problem()
    env = ActiveClassificationEnv(p, max_views=2, decide=decide)
    for seed in range(20):
        env.reset(seed=seed)
        _, _, term0, trunc0, _ = env.step(0)
        assert not term0 and not trunc0
        _, r1, term, trunc, info = env.step(1)
        assert term and not trunc and info["forced_decision"] is True
        assert r1 == pytest.approx(-2.0 - p.loss[info["decision"], info["hypothesis"]])


def test_only_a_time_limit_wrapper_truncates():
    env = gym.make(ENV_ID, problem=_problem(), max_episode_steps=1)
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(0)
    assert trunc and not term and "decision" not in info  # cut short before any decision
    env.close()


def test_action_masks_for_sb3_contrib_and_through_wrappers():
    env = gym.make(ENV_ID, problem=_problem())
    _, info = env.reset(seed=0)
    env.step(1)
    expected = [True, False, True, True, True]
    assert env.unwrapped.action_masks().tolist() == expected
    # what SB3's vector environments call (gymnasium wrappers do not forward attributes)
    assert env.has_wrapper_attr("action_masks")
    got = env.get_wrapper_attr("action_masks")()
    assert got.dtype == bool and got.tolist() == expected
    assert info["action_mask"].dtype == np.int8
    env.close()


def test_rgb_array_render_shows_belief_views_and_decision():
    from activeclass.envs.rendering import BAR_WIDTH, render_rgb

    # SB3's make_vec_env passes render_mode="rgb_array"
    env = ActiveClassificationEnv(_problem(), render_mode="rgb_array")
    env.reset(seed=0)
    img0 = env.render()
    assert img0.dtype == np.uint8 and img0.ndim == 3 and img0.shape[2] == 3
    blue, orange = np.array([66, 133, 244]), np.array([255, 152, 0])

    def bar_lengths(img):
        return [int(n) for n in (img == blue).all(axis=-1).sum(axis=1) if n]

    # one bar row per hypothesis, as long as its probability (each bar row is 9 px high)
    lengths = sorted(set(bar_lengths(img0)))
    assert lengths == [round(BAR_WIDTH / 3)]
    _, _, _, _, info = env.step(0)
    img1 = env.render()
    want = {round(float(p) * BAR_WIDTH) for p in env._belief.probs} - {0}
    assert set(bar_lengths(img1)) == want
    assert (img1 == orange).all(axis=-1).any()  # the current view ...
    assert not np.array_equal(img0, img1)
    _, _, term, _, info = env.step(2 + env._hypothesis)  # the right decision
    assert term and info["loss"] == 0
    img2 = env.render()
    assert (img2 == np.array([52, 168, 83])).all(axis=-1).any()  # green text: correct
    # labels: the problem's names are drawn, so other names give another picture there only
    args = (np.array([0.2, 0.8]), np.array([True, False]), 0, 2, None, None)
    a = render_rgb(*args, hypotheses=["mine", "rock"])
    b = render_rgb(*args, hypotheses=["tire", "rock"])
    rows = np.flatnonzero((a != b).any(axis=(1, 2)))
    assert 0 < len(rows) <= 11  # one text line differs
    # the debugging mode adds the true class, which the plain frame never shows
    debug = render_rgb(*args, hypotheses=["mine", "rock"], truth=1)
    assert debug.shape[0] > a.shape[0]
    made = gym.make(ENV_ID, problem=_problem(), render_mode="rgb_array")
    check_env(made.unwrapped)  # with a spec, so the checker also tries the other render modes
    made.close()


def test_render_truth_is_off_by_default_and_named_when_on():
    env = ActiveClassificationEnv(_problem(), render_mode="ansi")
    env.reset(seed=0)
    assert "true:" not in env.render()
    env = ActiveClassificationEnv(_problem(), render_mode="ansi", render_truth=True)
    env.reset(seed=0)
    assert f"true: {env.problem.hypotheses[env._hypothesis]}" in env.render()


def test_many_hypotheses_are_summed_beyond_the_row_limit():
    from activeclass.envs.rendering import MAX_ROWS, render_rgb

    probs = np.full(40, 1 / 40)
    small = render_rgb(
        probs[:MAX_ROWS] / probs[:MAX_ROWS].sum(), np.zeros(3, bool), -1, 2, None, None
    )
    big = render_rgb(probs, np.zeros(3, bool), -1, 2, None, None)
    # MAX_ROWS - 1 rows and one "+ 29 more" line: as high as MAX_ROWS rows, not 40
    assert big.shape == small.shape


def test_ansi_render_names_views_taken_and_decision():
    env = ActiveClassificationEnv(_problem(), render_mode="ansi")
    env.reset(seed=0)
    env.step(0)
    text = env.render()
    assert text.startswith("step 1, view 0, taken: v0, belief: h0=")
    env.step(2)
    assert "decision: " in env.render()
    with pytest.raises(ac.InvalidProblem, match="render_mode = 'human'"):
        ActiveClassificationEnv(_problem(), render_mode="human")


def test_default_problem_makes_looking_worth_it():
    # with unit costs deciding at once is optimal and an agent learns nothing
    from activeclass.envs import DEMO_VIEW_COST, demo_problem

    p = demo_problem()
    assert np.allclose(p.start_costs, DEMO_VIEW_COST)
    b = p.initial_belief()
    decide_now = ac.expected_loss(p, b)  # 2/3: uniform prior, 0/1 loss
    look_once = DEMO_VIEW_COST + ac.expected_loss_after(p, b)  # one look, then decide
    assert decide_now == pytest.approx(2 / 3)
    assert look_once.min() < decide_now - 0.1


def _preferring(order):
    """An agent that takes the first available view of ``order``, then decides 0."""

    def agent(obs, mask):
        for a in order:
            if mask[a]:
                return a
        return len(mask) - 1

    return agent


def test_gym_policy_with_the_mask_never_picks_a_taken_view():
    p = _problem()
    masked = GymPolicy(_preferring([1, 0]), name="masked", masked=True)
    df = ac.evaluate(p, masked, max_views=2, n_episodes=30, rng=0)
    for _, ep in df.groupby("episode"):
        views = ep.view.to_numpy()[1:]
        assert views.tolist() == [1, 0]  # both views, in preference order, never a repeat
    # without the mask, the same preference picks the taken view 1 again: counted as "stop"
    blind = GymPolicy(lambda obs: 1, name="blind")
    df = ac.evaluate(p, blind, max_views=2, n_episodes=5, rng=0)
    assert df.step.max() == 1


def test_gym_policy_mask_matches_the_environment():
    p = _problem()
    seen = []

    def agent(obs, mask):
        seen.append(mask.copy())
        return 0 if mask[0] else 2

    ac.evaluate(p, GymPolicy(agent, masked=True), max_views=2, n_episodes=1, rng=0)
    env = ActiveClassificationEnv(p)
    env.reset(seed=0)
    first = env.action_masks()
    env.step(0)
    np.testing.assert_array_equal(seen[0], first)
    np.testing.assert_array_equal(seen[1], env.action_masks())
    auto = GymPolicy(agent, masked=True, decide="auto")
    seen.clear()
    ac.evaluate(p, auto, max_views=1, n_episodes=1, rng=0)
    assert seen[0].shape == (p.n_views,)
    with pytest.raises(ac.InvalidArgument, match="decide = 'later'"):
        GymPolicy(agent, decide="later")


def test_score_own_decisions_charges_the_agent_not_the_bayes_decision():
    p = _problem()

    def contrarian(obs, mask):
        # one look at view 1, then decide the least likely hypothesis
        return 1 if mask[1] else p.n_views + int(np.argmin(obs))

    pol = GymPolicy(contrarian, name="contrarian", masked=True)
    df = ac.evaluate(p, [pol, "ig-adaptive"], max_views=2, n_episodes=40, rng=3)
    scored = pol.score_own_decisions(p, df)
    last = scored[scored.policy == "contrarian"].groupby("episode").tail(1)
    assert last.agent_decided.all() and (last.step == 1).all()
    for _, row in last.iterrows():
        b = ac.update(p, p.initial_belief(), int(row.view), int(row.outcome))
        assert row.decision == int(np.argmin(b.probs))
        assert row.loss == p.loss[row.decision, row.hypothesis]
    bayes = df[df.policy == "contrarian"].groupby("episode").tail(1)
    assert last.loss.mean() > bayes.loss.mean()  # the Bayes decision flattered the agent
    # other policies' rows are untouched
    other = scored.policy == "ig-adaptive"
    pd_testing = pytest.importorskip("pandas.testing")
    pd_testing.assert_frame_equal(scored[other].drop(columns="agent_decided"), df[other])


def test_score_own_decisions_keeps_the_bayes_decision_when_the_budget_ends_the_episode():
    p = _problem()
    pol = GymPolicy(_preferring([0, 1]), masked=True)
    df = ac.evaluate(p, pol, max_views=2, n_episodes=10, rng=0)
    scored = pol.score_own_decisions(p, df)
    assert not scored.agent_decided.any()
    pd_testing = pytest.importorskip("pandas.testing")
    pd_testing.assert_frame_equal(scored.drop(columns="agent_decided"), df)


class _FakeMaskableModel:
    """The ``predict`` signature of sb3-contrib's MaskablePPO (no torch needed)."""

    def __init__(self):
        self.masks = []

    def predict(self, observation, state=None, episode_start=None, deterministic=False,
                action_masks=None):  # fmt: skip
        self.masks.append(np.asarray(action_masks).copy())
        return np.array(int(np.flatnonzero(action_masks)[0])), None


def test_gym_policy_from_a_maskable_model_passes_the_mask():
    p = _problem()
    model = _FakeMaskableModel()
    pol = GymPolicy.from_model(model, name="maskable")
    assert pol.masked
    df = ac.evaluate(p, pol, max_views=2, n_episodes=3, rng=0)
    assert all(ep.view.tolist()[1:] == [0, 1] for _, ep in df.groupby("episode"))
    assert model.masks[0].dtype == bool and model.masks[-1].tolist() == [
        False,
        True,
        True,
        True,
        True,
    ]


def test_the_documented_make_forms(tmp_path):
    # a fresh interpreter: the registry knows nothing of ours until one of the forms runs
    code = textwrap.dedent(
        """
        import gymnasium as gym
        try:
            gym.make("activeclass/ActiveClassification-v0")
        except gym.error.NamespaceNotFound as exc:
            print("without:", type(exc).__name__)
        env = gym.make("activeclass.envs:activeclass/ActiveClassification-v0")
        print("prefix:", env.spec.id)
        import activeclass.envs
        print("import:", gym.make(activeclass.envs.ENV_ID).spec.id)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:3] == [
        "without: NamespaceNotFound",
        f"prefix: {ENV_ID}",
        f"import: {ENV_ID}",
    ]
    # the module docstring documents exactly these forms
    import activeclass.envs as envs

    doc = envs.__doc__ or ""
    assert f'"activeclass.envs:{ENV_ID}"' in doc and "NamespaceNotFound" in doc


# -- actions and arguments (issue 24, item 2) ---------------------------------------------------

from activeclass.envs import EnvError, InvalidAction, ResetNeeded  # noqa: E402


@pytest.mark.parametrize(
    "action",
    [1.7, np.array(0.99), float("nan"), float("inf"), None, [0], {}, "1", np.array([1, 2]),
     np.float64(1.0), True, np.bool_(False), 1e300],
    ids=repr,
)  # fmt: skip
def test_step_refuses_anything_but_an_integer_action(action):
    env = gym.make(ENV_ID, problem=_problem())
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action = .*: expected an integer action in 0\.\.4"):
        env.step(action)


@pytest.mark.parametrize("action", [-1, 5, 2**63, np.int64(-5)])
def test_step_refuses_integers_outside_the_action_space(action):
    env = ActiveClassificationEnv(_problem())
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action = .*: out of the action space 0\.\.4"):
        env.step(action)


def test_the_env_errors_are_activeclass_and_gymnasium_errors():
    for cls, gym_cls in ((EnvError, gym.error.Error), (InvalidAction, gym.error.InvalidAction),
                         (ResetNeeded, gym.error.ResetNeeded)):  # fmt: skip
        assert issubclass(cls, (ac.InvalidArgument)) and issubclass(cls, gym_cls)
        assert issubclass(cls, ValueError) and issubclass(cls, ac.InvalidProblem)
    env = ActiveClassificationEnv(_problem())
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(0)


@pytest.mark.parametrize("action", [0, np.int64(1), np.array(2), np.uint8(3)], ids=repr)
def test_integer_actions_of_every_kind_are_taken(action):
    env = ActiveClassificationEnv(_problem())
    env.reset(seed=0)
    env.step(action)
    assert env._steps == (int(action) < 2)  # a decide action ends the episode, no view taken


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"invalid_penalty": float("nan")}, r"invalid_penalty = nan: expected a finite number >= 0"),
        ({"invalid_penalty": -1}, r"invalid_penalty = -1"),
        ({"invalid_penalty": "1"}, r"invalid_penalty = '1'"),
        ({"invalid_penalty": None}, r"invalid_penalty = None"),
        ({"invalid_penalty": True}, r"invalid_penalty = True"),
        ({"max_view": 3}, r"'max_view': unknown keyword argument .*did you mean 'max_views'"),
        ({"colour": 3}, r"'colour': unknown keyword argument .* it takes problem, max_views"),
        ({"max_views": 2.5}, r"max_views = 2.5: expected an integer >= 1"),
        ({"observe_last": "no"}, r"observe_last = 'no': expected True or False"),
        ({"stop": 3}, r"stop = 3: expected an activeclass.stopping rule"),
        ({"stop": ac.stopping.MaxViews(1)}, r"stop: only decide='auto' uses a stop rule"),
        ({"decide": ["auto"]}, r"decide = \['auto'\]"),
        ({"render_mode": ["ansi"]}, r"render_mode = \['ansi'\]"),
    ],
)  # fmt: skip
def test_bad_constructor_arguments_are_env_errors(kwargs, match):
    with pytest.raises(EnvError, match=match):
        ActiveClassificationEnv(_problem(), **kwargs)
    if "render_mode" in kwargs:  # gym.make reads render_mode itself before the env sees it
        return
    with pytest.raises(EnvError, match=match):  # the same through gym.make
        gym.make(ENV_ID, problem=_problem(), **kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, float("nan"), True, "0", [0]], ids=repr)
def test_reset_refuses_bad_seeds_and_options(seed):
    env = ActiveClassificationEnv(_problem())
    with pytest.raises(EnvError, match=r"seed = .*: expected None or an integer >= 0"):
        env.reset(seed=seed)
    with pytest.raises(EnvError, match=r"options = \{'x': 1\}: this environment takes no options"):
        env.reset(options={"x": 1})
    env.reset(seed=np.int64(3))  # a numpy integer seeds as the same Python int does
    first = [env._hypothesis, env.np_random.random()]
    env.reset(seed=3)
    assert [env._hypothesis, env.np_random.random()] == first


def test_a_gym_policy_returning_a_float_is_refused_not_rounded():
    with pytest.raises(InvalidAction, match=r"action = 1.7"):
        ac.evaluate(_problem(), GymPolicy(lambda obs: 1.7), max_views=1, n_episodes=2)
