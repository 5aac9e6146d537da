"""
Your own classifier's scores as observations
============================================

A classifier names a class with some confidence; a :class:`~activeclass.models.SoftScoreModel`
keeps the whole score vector as the outcome of a view, so a confident view counts for more
than a hesitant one. Here a small synthetic multi-view image set: three object classes seen at
12 yaws, one tiny 8 x 8 image per (object, yaw). A box and a pipe are long seen broadside and
short end-on, where the box looks like the drum; the drum looks the same from everywhere. A
scikit-learn logistic regression scores the images; its held-out cross-validation scores per
(view, class) are the model's outcome samples, and :class:`~activeclass.models.PosteriorRatio`
turns a score vector into a likelihood.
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
n_train, n_test = 8, 20  # objects per class
train = np.concatenate(
    [images(c, n_train, rng) for c in range(3)]
)  # (3 * n_train, m, 64)
test = np.concatenate([images(c, n_test, rng) for c in range(3)])
y_train, y_test = (
    np.repeat(np.arange(3), n_train),
    np.repeat(np.arange(3), n_test),
)

# %%
# One classifier for all views. Held-out scores come from folds that leave whole objects out
# (an object's other views would otherwise leak into its score), and give the temperature.
x = train.reshape(-1, 64)
labels = np.repeat(y_train, m)
objects = np.repeat(np.arange(len(train)), m)
clf = LogisticRegression(C=0.1, max_iter=2000)
proba = cross_val_predict(
    clf, x, labels, groups=objects, cv=GroupKFold(4), method="predict_proba"
)
held_out = np.log(np.clip(proba, 1e-300, None)).reshape(len(train), m, 3)
temperature = fit_temperature(held_out.reshape(-1, 3), labels)
print(
    "held-out accuracy of one view "
    f"{np.mean(held_out.argmax(-1) == y_train[:, None]):.3f}"
)
print(f"temperature {temperature:.2f}")

# samples[view, class, s]: the held-out score vectors of the n_train objects of that class
samples = held_out.reshape(3, n_train, m, 3).transpose(2, 0, 1, 3)
lik = PosteriorRatio(
    temperature, np.log(np.bincount(labels) / len(labels)), n_views=m
)
model = SoftScoreModel(lik, samples)
problem = ac.Problem(
    model, hypotheses=classes, views=[f"{d}°" for d in range(0, 360, 30)]
)
print("information gain per view (nats):")
print(np.round(model.information_gain(problem.prior), 2))

# %%
# The test objects' recorded scores (from the classifier fitted on all training objects) are
# replayed: each policy chooses which yaws of each object to look at.
clf.fit(x, labels)
observed = classifier_scores(clf, test.reshape(-1, 64)).reshape(len(test), m, 3)
df = ac.evaluate(
    problem,
    ["random", "ig-adaptive"],
    max_views=4,
    observations=observed,
    hypotheses=y_test,
    random_orderings=20,
)
acc = df.groupby(["policy", "step"]).correct.mean().unstack("step").round(3)
print(acc)
taken = (
    df[(df.policy == "ig-adaptive") & (df.step > 0)]
    .groupby("episode")
    .view.apply(tuple)
)
print(
    "ig-adaptive's most frequent view sequences:\n",
    taken.value_counts().head(3).to_dict(),
)

fig, ax = plt.subplots(figsize=(5, 3.2))
performance(df, "correct", ax=ax, error="sem")
ax.set(ylabel="accuracy on the test objects")
fig.tight_layout()

# %%
# What this shows: here ig-adaptive does *not* beat random views; on this set it does worse
# (the table above). The objects are mirror-symmetric, so yaws ``k`` and ``k + 180°`` (and
# ``k`` and ``-k``) show the same image up to pixel noise, and an object whose size fools the
# classifier at one yaw fools it at its mirror yaw too. The model assumes views independent
# given the class, so the greedy choice takes looks that repeat earlier ones (the sequences
# printed above pair 270° with 90° and 0° with 180°), while random views spread out. The per-view gains also come from only ``n_train = 8``
# held-out samples per (view, class), so the best-looking view is partly noise.
# ``tau < 1`` (:func:`~activeclass.models.fit_tau`) discounts repeated evidence in the belief
# but does not tell the planner which views repeat each other.
