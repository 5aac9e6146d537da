"""
Unknown pose
============

When the vehicle does not know how the object is turned, the view index is no longer an
absolute yaw: it is a rotation from the first look. The same
:class:`~activeclass.models.SoftScoreModel` with ``pose="unknown"`` has the hypotheses
``h = c * M + s`` (class ``c`` first seen at yaw bin ``s``), ``N = C x M`` of them, and view
``r`` shows yaw ``(s + r) mod M``. The decision is still the class: ``model.loss()`` is 0 when
the named class is the class of the true hypothesis, whatever its pose. The image set, the
classifier and the held-out scores are those of the previous example, built the same way.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GroupKFold, cross_val_predict

import activeclass as ac
from activeclass.models import (
    PosteriorRatio,
    SoftScoreModel,
    classifier_scores,
    fit_temperature,
)
from activeclass.plot import performance

classes = ["box", "drum", "pipe"]
size = {
    "box": (3.0, 1.2, 1.2),
    "drum": (1.4, 1.4, 1.4),
    "pipe": (3.4, 0.7, 0.8),
}  # L, W, H
m = 12
yaw = np.arange(m) * 2 * np.pi / m
grid = np.linspace(-4, 4, 8)


def images(c, n, rng):
    """``(n, m, 64)``: n objects of class ``c`` (sizes jittered 10%), one image per yaw."""
    dims = np.array(size[classes[c]]) * rng.normal(1, 0.1, size=(n, 3))
    length, width, height = dims[:, :1], dims[:, 1:2], dims[:, 2:]
    seen = np.abs(length * np.cos(yaw)) + np.abs(
        width * np.sin(yaw)
    )  # (n, m) apparent width
    x = np.exp(-((grid[None, None, None, :] / seen[..., None, None]) ** 2))
    y = np.exp(-((grid[None, None, :, None] / height[..., None, None]) ** 2))
    img = x * y + rng.normal(0, 0.15, size=(n, m, 8, 8))
    return img.reshape(n, m, 64)


rng = np.random.default_rng(0)
n_train, n_test = 8, 6
train = np.concatenate([images(c, n_train, rng) for c in range(3)])
test = np.concatenate([images(c, n_test, rng) for c in range(3)])
y_train, y_test = (
    np.repeat(np.arange(3), n_train),
    np.repeat(np.arange(3), n_test),
)
x, labels = train.reshape(-1, 64), np.repeat(y_train, m)
clf = LogisticRegression(C=0.1, max_iter=2000)
proba = cross_val_predict(
    clf,
    x,
    labels,
    groups=np.repeat(np.arange(len(train)), m),
    cv=GroupKFold(4),
    method="predict_proba",
)
held_out = np.log(np.clip(proba, 1e-300, None)).reshape(len(train), m, 3)
samples = held_out.reshape(3, n_train, m, 3).transpose(2, 0, 1, 3)
lik = PosteriorRatio(
    fit_temperature(held_out.reshape(-1, 3), labels),
    np.log(np.full(3, 1 / 3)),
    n_views=m,
)
known = SoftScoreModel(lik, samples)

# %%
# The unknown-pose model and its problem: 36 hypotheses, 3 decisions (the classes).
model = known.with_pose("unknown")
problem = ac.Problem(
    model,
    loss=model.loss(),
    decisions=classes,
    hypotheses=[f"{c}@{30 * s}°" for c in classes for s in range(m)],
    views=[f"rotate {30 * r}°" for r in range(m)],
)
print(model)
print("decisions:", problem.n_decisions)
print("class of hypotheses 0, 12, 35:", model.class_of([0, 12, 35]))
print(
    "information gain per rotation:\n",
    np.round(model.information_gain(problem.prior), 2),
)

# %%
# Replay each test object from every start yaw ``s``: the rotation ``r`` shows its recorded
# yaw ``(s + r) mod M``, and the true hypothesis is ``c * M + s``.
# From the uniform prior every rotation gains the same (printed above): nothing tells the
# rotations apart before the first look, so ig-adaptive's first look is rotation 0.
clf.fit(x, labels)
recorded = classifier_scores(clf, test.reshape(-1, 64)).reshape(len(test), m, 3)
s, r = np.arange(m)[:, None], np.arange(m)[None, :]
observed = recorded[:, (s + r) % m].reshape(
    -1, m, 3
)  # (objects * starts, rotations, 3)
truth = (y_test[:, None] * m + np.arange(m)).ravel()
df = ac.evaluate(
    problem,
    ["random", "ig-adaptive"],
    max_views=4,
    observations=observed,
    hypotheses=truth,
    random_orderings=1,
)
acc = df.groupby(["policy", "step"]).correct.mean().unstack("step").round(3)
print("accuracy of the class decision:")
print(acc)
print("its standard error:")
print(df.groupby(["policy", "step"]).correct.sem().unstack("step").round(3))

fig, ax = plt.subplots(figsize=(5, 3.2))
performance(df, "correct", ax=ax, error="sem")
ax.set(ylabel="accuracy of the class decision")
fig.tight_layout()

# %%
# What this shows: ``ac.evaluate`` scores the class decision (``correct`` is judged by
# ``model.loss()``, so naming the right class at the wrong pose is right). On this set
# ig-adaptive and random views end up within about one standard error of each other: the
# unknown-pose planner is no better than random here. A likely reason is the one of the
# previous example: mirror-symmetric objects repeat their errors across views, which a model
# of views independent given the hypothesis does not know.
