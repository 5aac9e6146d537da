"""Feature-level observation models, learned from data, over discrete and continuous views.

- :mod:`~activeclass.models.feature`: :class:`FeatureModel`, ``K`` conditionally independent
  features revealed by views (deterministic or class-dependent visibility), exact or Monte Carlo
  information gain; compiles to a :class:`~activeclass.TabularModel` when small.
- :mod:`~activeclass.models.learn`: estimate the features and the visibility from labelled
  training observations (Laplace smoothing, variance floors) and measure calibration.
- :mod:`~activeclass.models.kernel`: predict informativeness or likelihood parameters at untried
  continuous locations (Nadaraya-Watson, Gaussian-process regression).
- :mod:`~activeclass.models.dependence`: the conditional-independence assumption, a detector of
  dependent features and a merge remedy.

scikit-learn is optional: it is imported inside the functions that use it.
"""

from __future__ import annotations

from activeclass.models.dependence import (
    DependentFeatures,
    Merged,
    conditional_mutual_information,
    find_dependent_features,
    merge_features,
)
from activeclass.models.feature import (
    EXACT_LIMIT,
    Categorical,
    Continuous,
    Feature,
    FeatureModel,
    Gaussian,
    MonteCarloEstimate,
    MonteCarloGain,
)
from activeclass.models.kernel import (
    GaussianProcess,
    NadarayaWatson,
    interpolate_visibility,
    predict_information_gain,
)
from activeclass.models.learn import (
    Calibration,
    calibration,
    fit_feature_model,
    fit_features,
    fit_visibility,
)

__all__ = [
    "EXACT_LIMIT",
    "Calibration",
    "Categorical",
    "Continuous",
    "DependentFeatures",
    "Feature",
    "FeatureModel",
    "Gaussian",
    "GaussianProcess",
    "Merged",
    "MonteCarloEstimate",
    "MonteCarloGain",
    "NadarayaWatson",
    "calibration",
    "conditional_mutual_information",
    "find_dependent_features",
    "fit_feature_model",
    "fit_features",
    "fit_visibility",
    "interpolate_visibility",
    "merge_features",
    "predict_information_gain",
]
