"""
Your own observation model, with the library's argument checks
==============================================================

A model you write is called with arguments you do not control: a quality vector read from a
file, outcome indices from recorded data. :mod:`activeclass.utils.validation` holds the checks
the library itself uses, so your errors name the argument, the first bad index and its value,
as the library's do, and nothing is silently cast (complex, masked and object arrays,
strings and bools as indices are refused).

The model below is a noisy class sensor: view ``m`` reports the true class with probability
``quality[m]`` and otherwise one of the other classes, uniformly. It checks its arguments,
implements the :class:`~activeclass.ObservationModel` methods (planning delegates to the
equivalent table), passes :func:`activeclass.utils.check_observation_model`, and runs in
:func:`activeclass.evaluate` like a built-in model.
"""

import matplotlib.pyplot as plt
import numpy as np

import activeclass as ac
from activeclass.utils import check_observation_model
from activeclass.utils.validation import (
    as_float_array,
    as_index_array,
    check_finite,
    check_int,
    check_names,
    check_nonnegative,
    format_index,
)


class NoisyLabel:
    """View ``m`` names the true class with probability ``quality[m]``,
    else a wrong one."""

    def __init__(self, quality, n_classes, class_names=None):
        q = as_float_array("quality", quality, ndim=1)
        check_finite("quality", q)
        check_nonnegative("quality", q)
        over = np.flatnonzero(q > 1)
        if over.size:
            i = int(over[0])
            raise ac.InvalidProblem(
                f"quality{format_index(i)} = {float(q[i])!r}: must be <= 1"
            )
        self.quality = q
        self.k = check_int("n_classes", n_classes, minimum=2)
        self.class_names = check_names(
            "class_names", class_names, self.k, "class"
        )
        wrong = (1 - q) / (self.k - 1)
        eye = np.eye(self.k)
        # likelihood[m, o, h] = P(o | m, h): the same model as a table,
        # for the planners
        self.table = ac.TabularModel(
            q[:, None, None] * eye + wrong[:, None, None] * (1 - eye)
        )

    n_hypotheses = property(lambda self: self.k)
    n_views = property(lambda self: self.quality.size)
    n_outcomes = property(lambda self: self.k)

    def check_outcomes(self, name, outcomes, n):
        out = as_index_array(name, outcomes, self.k, what="outcome")
        if out.ndim != 0 and out.shape != (n,):
            raise ac.InvalidProblem(
                f"{name}: expected shape ({n},), got {out.shape}"
            )
        return out

    def log_likelihood(self, views, outcomes):
        q = self.quality[views][..., None]  # (B, 1)
        right = np.asarray(outcomes)[..., None] == np.arange(self.k)  # (B, N)
        with np.errstate(
            divide="ignore"
        ):  # quality 1: a wrong label is impossible
            return np.log(np.where(right, q, (1 - q) / (self.k - 1)))

    def sample(self, views, hypotheses, *, rng):
        views, hypotheses = np.asarray(views), np.asarray(hypotheses)
        right = rng.random(views.shape) < self.quality[views]
        shift = 1 + rng.integers(
            self.k - 1, size=views.shape
        )  # a wrong class, uniformly
        return np.where(
            right, hypotheses, (hypotheses + shift) % self.k
        ).astype(np.intp)

    def information_gain(self, probs):
        return self.table.information_gain(probs)

    def expected_loss_after(self, probs, loss):
        return self.table.expected_loss_after(probs, loss)


# %%
# Bad arguments, and what the model says about them: each message names the argument, the
# index and the value.

bad_calls = {
    "a NaN quality": lambda: NoisyLabel([0.9, 0.7, float("nan")], 3),
    "a quality above 1": lambda: NoisyLabel([0.9, 1.2], 3),
    "one class": lambda: NoisyLabel([0.9], 1),
    "a repeated name": lambda: NoisyLabel([0.9], 2, ["car", "car"]),
    "complex numbers": lambda: NoisyLabel(np.array([0.9 + 1j]), 2),
    "an outcome out of range": lambda: NoisyLabel([0.9], 3).check_outcomes(
        "outcomes", [0, 3], 2
    ),
}
for what, call in bad_calls.items():
    try:
        call()
    except ac.InvalidArgument as err:  # InvalidProblem (data) is a subclass of it
        print(f"{what:>24}: {err}")

# %%
# A good model passes the conformance checker (shapes, normalization, the sampler against the
# likelihood, information gain within its bounds) and plans like any other.

model = NoisyLabel(np.linspace(0.45, 0.9, 8), 4, ["car", "truck", "van", "bus"])
print(check_observation_model(model))

problem = ac.Problem(model, hypotheses=list(model.class_names))
df = ac.evaluate(
    problem, ["ig-adaptive", "random"], max_views=5, n_episodes=300, rng=0
)
fig, ax = plt.subplots(figsize=(5, 3.4))
for name, g in df.groupby("policy", sort=False):
    acc = g.groupby("step")["correct"].mean()
    ax.plot(acc.index, acc.to_numpy(), marker="o", label=name)
ax.set(
    xlabel="views taken",
    ylabel="accuracy",
    title="NoisyLabel, 4 classes, 8 views",
)
ax.legend()
