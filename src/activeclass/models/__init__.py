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
- :mod:`~activeclass.models.softscore`: :class:`SoftScoreModel`, outcomes are a classifier's
  score vectors (a Monte Carlo gain over held-out scores), and the score models' base;
  :mod:`~activeclass.models.empirical`: :class:`EmpiricalScoreModel`, the self-consistent one
  (exact objectives over held-out atoms).
- :mod:`~activeclass.models.scorelik`: their likelihoods (:class:`PosteriorRatio`,
  :class:`ScoreKDE`) and fits (temperature, tempering exponent, kernel bandwidth).
- :mod:`~activeclass.models.templates`: :class:`PoseTemplates`, pose-aware likelihood of a
  descriptor by interpolating between training yaws (known and unknown pose).

scikit-learn is optional: it is imported inside the functions that use it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from activeclass._lazy import lazy_names

if TYPE_CHECKING:  # what the names are, for type checkers; loaded on first use below
    from activeclass.models.dependence import (
        DependentFeatures,
        Merged,
        conditional_mutual_information,
        find_dependent_features,
        merge_features,
    )
    from activeclass.models.empirical import EmpiricalScoreModel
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
    from activeclass.models.scorelik import (
        PosteriorRatio,
        ScoreKDE,
        ScoreKDEFit,
        ScoreLikelihood,
        classifier_scores,
        cluster_se,
        fit_score_kde,
        fit_tau,
        fit_temperature,
    )
    from activeclass.models.softscore import SoftScoreModel
    from activeclass.models.templates import (
        PoseTemplates,
        TemplateFit,
        fit_templates,
        sequence_grid,
    )

__all__ = [
    "EXACT_LIMIT",
    "Calibration",
    "Categorical",
    "Continuous",
    "DependentFeatures",
    "EmpiricalScoreModel",
    "Feature",
    "FeatureModel",
    "Gaussian",
    "GaussianProcess",
    "Merged",
    "MonteCarloEstimate",
    "MonteCarloGain",
    "NadarayaWatson",
    "PoseTemplates",
    "PosteriorRatio",
    "ScoreKDE",
    "ScoreKDEFit",
    "ScoreLikelihood",
    "SoftScoreModel",
    "TemplateFit",
    "calibration",
    "classifier_scores",
    "cluster_se",
    "conditional_mutual_information",
    "find_dependent_features",
    "fit_feature_model",
    "fit_features",
    "fit_score_kde",
    "fit_tau",
    "fit_temperature",
    "fit_templates",
    "fit_visibility",
    "interpolate_visibility",
    "merge_features",
    "predict_information_gain",
    "sequence_grid",
]

# Public name -> the module that defines it (nothing heavy loads before a name is used).
_LAZY: dict[str, str] = {
    "EmpiricalScoreModel": "activeclass.models.empirical",
    "PosteriorRatio": "activeclass.models.scorelik",
    "ScoreKDE": "activeclass.models.scorelik",
    "ScoreKDEFit": "activeclass.models.scorelik",
    "ScoreLikelihood": "activeclass.models.scorelik",
    "fit_score_kde": "activeclass.models.scorelik",
    "SoftScoreModel": "activeclass.models.softscore",
    "classifier_scores": "activeclass.models.scorelik",
    "cluster_se": "activeclass.models.scorelik",
    "fit_tau": "activeclass.models.scorelik",
    "fit_temperature": "activeclass.models.scorelik",
    "PoseTemplates": "activeclass.models.templates",
    "TemplateFit": "activeclass.models.templates",
    "fit_templates": "activeclass.models.templates",
    "sequence_grid": "activeclass.models.templates",
    "MonteCarloGain": "activeclass.models.feature",
    "DependentFeatures": "activeclass.models.dependence",
    "Merged": "activeclass.models.dependence",
    "conditional_mutual_information": "activeclass.models.dependence",
    "find_dependent_features": "activeclass.models.dependence",
    "merge_features": "activeclass.models.dependence",
    "EXACT_LIMIT": "activeclass.models.feature",
    "Categorical": "activeclass.models.feature",
    "Continuous": "activeclass.models.feature",
    "Feature": "activeclass.models.feature",
    "FeatureModel": "activeclass.models.feature",
    "Gaussian": "activeclass.models.feature",
    "MonteCarloEstimate": "activeclass.models.feature",
    "GaussianProcess": "activeclass.models.kernel",
    "NadarayaWatson": "activeclass.models.kernel",
    "interpolate_visibility": "activeclass.models.kernel",
    "predict_information_gain": "activeclass.models.kernel",
    "Calibration": "activeclass.models.learn",
    "calibration": "activeclass.models.learn",
    "fit_feature_model": "activeclass.models.learn",
    "fit_features": "activeclass.models.learn",
    "fit_visibility": "activeclass.models.learn",
}

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
