"""
A feature model learned from data
=================================

A view often reveals several features, and what it reveals can depend on the class
(occlusion). Here a bright highlight (binary) and a shadow length (metres): view 0 shows the
highlight, view 1 the shadow (rocks hide it 60% of the time), view 2 both. We sample labelled
training data from a known model, learn a model back, check its calibration, and plan with it.
"""

import matplotlib.pyplot as plt
import numpy as np

import activeclass as ac
from activeclass.models import Categorical, FeatureModel, Gaussian
from activeclass.models.learn import calibration, fit_feature_model
from activeclass.plot import performance

truth = FeatureModel(
    [
        Categorical([[0.2, 0.8], [0.6, 0.4]]),
        Gaussian(mean=[1.0, 1.6], std=[0.3, 0.5]),
    ],
    visibility=[[[1, 1], [0, 0]], [[0, 0], [1.0, 0.4]], [[1, 1], [1, 1]]],
)
rng = np.random.default_rng(0)
h, v = rng.integers(2, size=3000), rng.integers(3, size=3000)
model = fit_feature_model(
    truth.sample(v, h, rng=rng), h, v, kinds=["categorical", "gaussian"]
)
print("learned shadow means:", model.features[1].mean.round(2))
ht, vt = rng.integers(2, size=2000), rng.integers(3, size=2000)
cal = calibration(model, truth.sample(vt, ht, rng=rng), ht, vt)
print(f"expected calibration error {cal.ece:.3f}")

# %%
# The learned model is an observation model like a table: plan and evaluate with it.
problem = ac.Problem(model, hypotheses=["mine", "rock"])
est = model.information_gain_with_se(problem.prior)
print("information gain per view:", np.round(est.value, 3), "exact:", est.exact)
df = ac.evaluate(
    problem, ["random", "ig-adaptive"], max_views=2, n_episodes=300, rng=0
)
fig, ax = plt.subplots(figsize=(5, 3.2))
performance(df, "correct", ax=ax, error="sem")
