"""``ActiveClassificationEnv``: an activeclass Problem as a Gymnasium environment.

Actions are the ``M`` views followed, when ``decide="action"``, by one "decide ``d``" action per
decision. The observation is the belief (optionally with the last view and outcome and the
views taken). The reward is minus the travel cost of each view and minus the loss
``loss[d, h]`` of the decision. ``reset(seed=...)`` draws the true hypothesis from the prior.

Reward and termination
----------------------
* A view costs ``-step_cost`` (the problem's travel cost from the current view).
* A decide action ``d`` (index ``M + d``) ends the episode with ``-loss[d, h]``:
  ``terminated=True``.
* When the view budget is used up (or, with ``decide="auto"``, the stop rule fires or no view is
  left) the Bayes decision of the final belief is charged in the same step and the episode
  ends with ``terminated=True``: the final reward is already paid, so an RL library must not
  bootstrap a value beyond it. ``info["forced_decision"]`` says the decision was the Bayes one.
* The environment never sets ``truncated``; only a wrapper that cuts episodes short without
  the final reward does (e.g. ``gym.make(..., max_episode_steps=k)`` with ``k`` below the
  budget).

Action masks
------------
A view that may not be taken (already taken, revisits off) is masked. The mask is in
``info["action_mask"]`` (int8) and from :meth:`ActiveClassificationEnv.action_masks` (bool,
the method sb3-contrib's ``MaskablePPO`` looks for). Chosen anyway, a masked view costs
``invalid_penalty``, yields no observation and counts toward the view budget, so random agents
and Gymnasium's checker never raise. Through wrappers (``gym.make`` adds some) call
``env.unwrapped.action_masks()`` or ``env.get_wrapper_attr("action_masks")()``; SB3's vector
environments find it themselves.

Errors
------
Anything the environment refuses raises :class:`EnvError`, which is an
:class:`activeclass.InvalidProblem` (so an ``activeclass.Error`` and a ``ValueError``) and a
``gymnasium.error.Error``: an unknown keyword argument or a bad value for the constructor, a
seed that is not an integer ``>= 0`` or options for :meth:`~ActiveClassificationEnv.reset`.
:meth:`~ActiveClassificationEnv.step` with anything but an integer in the action space (a
float such as ``1.7`` or ``np.array(0.99)``, NaN, None, a list, a string, an array of shape
``(2,)``) raises :class:`InvalidAction`, also a ``gymnasium.error.InvalidAction``; ``step``
on a finished episode raises :class:`ResetNeeded`, also a ``gymnasium.error.ResetNeeded``.
Integers are Python ``int`` (not ``bool``), numpy integer scalars and 0-d integer arrays, as
``gymnasium.spaces.Discrete.contains`` takes them.
"""

from __future__ import annotations

import difflib
import inspect
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from activeclass.belief import Belief, update
from activeclass.errors import InvalidProblem, echo
from activeclass.objectives import decide as bayes_decide
from activeclass.objectives import expected_loss
from activeclass.problem import Problem
from activeclass.stopping import StopRule

__all__ = [
    "DEMO_VIEW_COST",
    "ActiveClassificationEnv",
    "EnvError",
    "InvalidAction",
    "ResetNeeded",
    "check_action",
    "demo_problem",
]


class EnvError(InvalidProblem, gym.error.Error):
    """An argument the environment refuses: an ``activeclass`` error (``InvalidProblem``, a
    ``ValueError``) that is also a ``gymnasium.error.Error``."""


class InvalidAction(EnvError, gym.error.InvalidAction):
    """``step`` got something that is not an integer action in the action space."""


class ResetNeeded(EnvError, gym.error.ResetNeeded):
    """``step`` on a finished episode (or before the first ``reset``)."""


def _is_integer(value: Any) -> bool:
    """A Python int (not a bool), a numpy integer scalar or a 0-d integer array."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, (int, np.integer)):
        return True
    return (
        isinstance(value, np.ndarray)
        and value.shape == ()
        and np.issubdtype(value.dtype, np.integer)
    )


def check_action(action: Any, n_actions: int) -> int:
    """``action`` as an int in ``range(n_actions)``, or :class:`InvalidAction`.

    Accepts what ``gymnasium.spaces.Discrete(n_actions).contains`` accepts, except ``bool``:
    ``1.7``, ``np.array(0.99)``, NaN, ``None``, lists and strings are refused, never rounded.
    """
    if not _is_integer(action):
        raise InvalidAction(
            f"action = {echo(action)}: expected an integer action in 0..{n_actions - 1} (a "
            f"Python int, a numpy integer or a 0-d integer array), got {type(action).__name__}"
        )
    a = int(action)
    if not 0 <= a < n_actions:
        raise InvalidAction(f"action = {echo(action)}: out of the action space 0..{n_actions - 1}")
    return a


#: Cost of each look in :func:`demo_problem`: small beside the loss a decision can save (up to
#: 2/3), so looking pays and an agent has something to learn. With unit costs, deciding at
#: once is optimal.
DEMO_VIEW_COST = 0.05


def demo_problem() -> Problem:
    """The CLI demo's three hypotheses and three views, each look costing ``DEMO_VIEW_COST``.

    Used when no problem is given.
    """
    likelihood = np.array(
        [
            [[0.9, 0.5, 0.5], [0.1, 0.5, 0.5]],
            [[0.9, 0.9, 0.1], [0.1, 0.1, 0.9]],
            [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]],
        ]
    )
    return Problem(
        likelihood, costs=np.full(3, DEMO_VIEW_COST), hypotheses=["cube", "tetrahedron", "sphere"]
    )


class ActiveClassificationEnv(gym.Env):
    """Active classification as an episodic Gymnasium environment.

    Parameters
    ----------
    problem : Problem, optional
        Default :func:`demo_problem`.
    max_views : int, optional
        View budget per episode (default: the number of views, or 10 with revisits).
    decide : {"action", "auto"}, default "action"
        ``"action"``: the agent ends the episode with a decide action. ``"auto"``: only view
        actions; the Bayes decision is made when ``stop`` fires or the budget is used up.
    stop : StopRule, optional
        With ``decide="auto"``, when to decide (besides the budget).
    observe_last : bool, default False
        Add the last view and outcome to the observation (``0`` = none, else index + 1).
    observe_taken : bool, default False
        Add the set of views taken (``MultiBinary(M)``).
    invalid_penalty : float, default 1.0
        Cost of choosing a masked view.
    render_mode : {None, "ansi", "rgb_array"}
        ``"ansi"``: :meth:`render` returns a text line; ``"rgb_array"``: a uint8 image of shape
        ``(height, width, 3)`` showing the belief, the views taken and the decision, labelled
        with the problem's names (:mod:`activeclass.envs.rendering`).
    render_truth : bool, default False
        Debugging mode: the rendered frame (and the ``"ansi"`` line) also names the true
        hypothesis. Off by default, since an agent or a video must not be shown the answer.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}  # noqa: RUF012 - Gymnasium's convention

    def __init__(
        self,
        problem: Problem | None = None,
        *,
        max_views: int | None = None,
        decide: str = "action",
        stop: StopRule | None = None,
        observe_last: bool = False,
        observe_taken: bool = False,
        invalid_penalty: float = 1.0,
        render_mode: str | None = None,
        render_truth: bool = False,
        **unknown: Any,
    ) -> None:
        self._refuse_unknown(unknown)
        self.problem = demo_problem() if problem is None else problem
        if not isinstance(self.problem, Problem):
            raise EnvError(f"problem: expected an activeclass Problem, got {echo(problem)}")
        p = self.problem
        if not isinstance(decide, str) or decide not in ("action", "auto"):
            raise EnvError(f"decide = {echo(decide)}: expected 'action' or 'auto'")
        if max_views is None:
            max_views = 10 if p.allow_revisit else p.n_views
        if not _is_integer(max_views) or int(max_views) < 1:
            raise EnvError(f"max_views = {echo(max_views)}: expected an integer >= 1")
        if stop is not None and not isinstance(stop, StopRule):
            raise EnvError(f"stop = {echo(stop)}: expected an activeclass.stopping rule or None")
        if stop is not None and decide != "auto":
            raise EnvError(
                "stop: only decide='auto' uses a stop rule (with decide='action' the agent "
                "decides when to stop); pass decide='auto' or drop stop"
            )
        flags = (("observe_last", observe_last), ("observe_taken", observe_taken),
                 ("render_truth", render_truth))  # fmt: skip
        for name, flag in flags:
            if not isinstance(flag, (bool, np.bool_)):
                raise EnvError(f"{name} = {echo(flag)}: expected True or False")
        if (
            isinstance(invalid_penalty, (bool, np.bool_))
            or not isinstance(invalid_penalty, (int, float, np.integer, np.floating))
            or not math.isfinite(invalid_penalty)
            or invalid_penalty < 0
        ):
            raise EnvError(
                f"invalid_penalty = {echo(invalid_penalty)}: expected a finite number >= 0"
            )
        if observe_last and not p.enumerable:
            raise EnvError("observe_last: the problem's outcomes are not discrete")
        if render_mode is not None and (
            not isinstance(render_mode, str) or render_mode not in self.metadata["render_modes"]
        ):
            raise EnvError(
                f"render_mode = {echo(render_mode)}: expected None, 'ansi' or 'rgb_array'"
            )
        self.max_views = int(max_views)
        self.decide_mode = decide
        self.stop = stop
        self.observe_last = bool(observe_last)
        self.observe_taken = bool(observe_taken)
        self.invalid_penalty = float(invalid_penalty)
        self.render_mode = render_mode
        self.render_truth = bool(render_truth)
        self._make_spaces()
        self._belief: Belief = p.initial_belief()
        self._taken = np.zeros(p.n_views, dtype=bool)
        self._current = -1
        self._steps = 0
        self._cost = 0.0
        self._last = (0, 0)
        self._hypothesis = 0
        self._decision: int | None = None
        self._done = True

    # -- helpers -----------------------------------------------------------------------------
    def _refuse_unknown(self, unknown: dict[str, Any]) -> None:
        """An unknown keyword argument, named with the closest one the env takes."""
        if unknown:
            known = [k for k in inspect.signature(type(self).__init__).parameters][1:-1]
            bad = sorted(unknown)[0]
            near = difflib.get_close_matches(bad, known, n=1)
            raise EnvError(
                f"{echo(bad)}: unknown keyword argument of ActiveClassificationEnv"
                + (f"; did you mean {near[0]!r}?" if near else f"; it takes {', '.join(known)}")
            )

    def _make_spaces(self) -> None:
        """The action space (views, then decisions with ``decide='action'``) and the
        observation space (the belief, with the last view/outcome and the taken mask when
        asked)."""
        p = self.problem
        n_dec = p.n_decisions if self.decide_mode == "action" else 0
        self._n_actions = p.n_views + n_dec
        self.action_space = spaces.Discrete(self._n_actions)
        belief_space = spaces.Box(0.0, 1.0, shape=(p.n_hypotheses,), dtype=np.float64)
        if self.observe_last or self.observe_taken:
            parts: dict[str, spaces.Space[Any]] = {"belief": belief_space}
            if self.observe_last:
                parts["last_view"] = spaces.Discrete(p.n_views + 1)
                parts["last_outcome"] = spaces.Discrete(p.n_outcomes + 1)
            if self.observe_taken:
                parts["taken"] = spaces.MultiBinary(p.n_views)
            self.observation_space: spaces.Space[Any] = spaces.Dict(parts)
        else:
            self.observation_space = belief_space

    def _obs(self) -> Any:
        probs = np.clip(self._belief.probs, 0.0, 1.0)
        if not (self.observe_last or self.observe_taken):
            return probs
        out: dict[str, Any] = {"belief": probs}
        if self.observe_last:
            out["last_view"], out["last_outcome"] = self._last
        if self.observe_taken:
            out["taken"] = self._taken.astype(np.int8)
        return out

    def action_mask(self) -> NDArray[np.int8]:
        """1 for actions that may be taken now (views not taken unless revisits; decisions).

        Shape ``(n_actions,)``, the same as ``info["action_mask"]``.
        """
        p = self.problem
        views = np.ones(p.n_views, dtype=bool) if p.allow_revisit else ~self._taken
        if self.decide_mode == "action":
            return np.concatenate([views, np.ones(p.n_decisions, dtype=bool)]).astype(np.int8)
        return views.astype(np.int8)

    def action_masks(self) -> NDArray[np.bool_]:
        """:meth:`action_mask` as booleans: the method sb3-contrib's ``MaskablePPO`` calls."""
        return self.action_mask().astype(bool)

    def _info(self, **extra: Any) -> dict[str, Any]:
        info = {
            "action_mask": self.action_mask(),
            "expected_loss": float(expected_loss(self.problem, self._belief)),
            "views_taken": int(self._taken.sum()),
            "cost": self._cost,
        }
        info.update(extra)
        return info

    def _finish(self, decision: int, *, forced: bool) -> tuple[float, dict[str, Any]]:
        self._done = True
        self._decision = int(decision)
        h = self._hypothesis
        loss = float(self.problem.decision_loss(decision, h))
        return -loss, self._info(
            decision=int(decision), hypothesis=h, loss=loss, forced_decision=forced
        )

    # -- gymnasium API -----------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Start an episode: the true hypothesis is drawn from the prior.

        Parameters
        ----------
        seed : int >= 0, optional
            Reseeds the environment's generator (Python or numpy integer; not a bool, float or
            negative number).
        options : None or empty dict
            The environment takes no options.

        Raises
        ------
        EnvError
            A bad ``seed`` or any option.
        """
        if seed is not None:
            if not _is_integer(seed) or int(seed) < 0:
                raise EnvError(f"seed = {echo(seed)}: expected None or an integer >= 0")
            seed = int(seed)
        if options is not None and (not isinstance(options, dict) or options):
            raise EnvError(f"options = {echo(options)}: this environment takes no options")
        super().reset(seed=seed)
        p = self.problem
        self._hypothesis = int(self.np_random.choice(p.n_hypotheses, p=p.prior))
        self._belief = p.initial_belief()
        self._taken = np.zeros(p.n_views, dtype=bool)
        self._current = -1
        self._steps = 0
        self._cost = 0.0
        self._last = (0, 0)
        self._decision = None
        self._done = False
        return self._obs(), self._info()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self._done:
            raise ResetNeeded("step() called on a finished episode; call reset() first")
        p = self.problem
        a = check_action(action, self._n_actions)
        if a >= p.n_views:
            reward, info = self._finish(a - p.n_views, forced=False)
            return self._obs(), reward, True, False, info
        self._steps += 1
        if not p.allow_revisit and self._taken[a]:
            reward = -self.invalid_penalty
            info_extra: dict[str, Any] = {"invalid_action": True}
        else:
            cost = float(p.step_cost(self._current, a))
            outcome = p.model.sample(
                np.array([a]), np.array([self._hypothesis]), rng=self.np_random
            )[0]
            self._belief = update(p, self._belief, a, outcome)
            self._taken[a] = True
            self._current = a
            self._cost += cost
            if self.observe_last:
                self._last = (a + 1, int(outcome) + 1)
            reward = -cost
            info_extra = {"outcome": outcome}
        stop_now = False
        if self.decide_mode == "auto" and self.stop is not None:
            el = np.array([expected_loss(p, self._belief)])
            stop_now = bool(self.stop.should_stop(p, np.array([self._steps]), el)[0])
        nothing_left = self.decide_mode == "auto" and not self.action_mask()[: p.n_views].any()
        if stop_now or nothing_left or self._steps >= self.max_views:
            r2, info = self._finish(int(bayes_decide(p, self._belief)), forced=True)
            info.update(info_extra)
            # the final loss is charged here, so the episode is over, not cut short: an agent
            # that bootstrapped a value after it would count a future that does not exist
            return self._obs(), reward + r2, True, False, info
        return self._obs(), reward, False, False, self._info(**info_extra)

    def render(self) -> str | NDArray[np.uint8] | None:
        """The current state as text (``"ansi"``) or an RGB image (``"rgb_array"``)."""
        if self.render_mode == "ansi":
            return self._render_text()
        if self.render_mode == "rgb_array":
            from activeclass.envs.rendering import render_rgb

            p = self.problem
            return render_rgb(
                self._belief.probs,
                self._taken,
                self._current,
                p.n_decisions,
                self._decision,
                None if self._decision is None else self._decision_correct(),
                hypotheses=p.hypotheses,
                views=p.views,
                decisions=p.decisions,
                truth=self._hypothesis if self.render_truth else None,
            )
        return None

    def _decision_correct(self) -> bool:
        loss = self.problem.loss[:, self._hypothesis]
        return bool(loss[self._decision] <= loss.min() + 1e-12)

    def _render_text(self) -> str:
        p = self.problem
        probs = ", ".join(
            f"{n}={b:.3f}" for n, b in zip(p.hypotheses, self._belief.probs, strict=True)
        )
        taken = ",".join(p.views[j] for j in np.flatnonzero(self._taken)) or "none"
        text = f"step {self._steps}, view {self._current}, taken: {taken}, belief: {probs}"
        if self._decision is not None:
            verdict = "correct" if self._decision_correct() else "wrong"
            text += f", decision: {p.decisions[self._decision]} ({verdict})"
        if self.render_truth:
            text += f", true: {p.hypotheses[self._hypothesis]}"
        return text
