"""Candidate observation models of the benchmark, each fitted and cross-validated on training only.

A candidate is a :class:`CandidateSpec` in the registry :data:`CANDIDATES`: a descriptor of
the images (:func:`~activeclass.experiments.multiview.descriptors.make_descriptor`), a
likelihood family and the function that fits it on a split's training images. The run's config
names the candidates it fits (:func:`default_candidates` unless told); nothing reads a family
off a name. Adding a candidate is one :func:`register_candidate` call. The built-in ones:

``logreg-pixels``, ``logreg-hog``, ``klogreg-pixels+hog+lbp``, ``logreg-hog+colour`` (likelihood ``posterior-ratio``)
    Soft scores: a classifier (:mod:`~activeclass.experiments.multiview.classifiers`:
    ``logreg``, multinomial logistic regression on standardized descriptors, or
    ``kernel-logreg``, the same on random RBF features; the spec's ``classifier``) on a
    descriptor (``+`` joins descriptors); the outcome is its log-probability vector, the
    likelihood the calibrated posterior over the prior (:class:`activeclass.models.PosteriorRatio`,
    the same at every view), the temperature fitted on held-out scores.
``ekde-pixels``, ``ekde-hog``, ``ekde-klogreg-pixels+hog+lbp``, ``ekde-logreg-hog+colour`` (``empirical-score-kde``)
    The same classifiers and outcomes; the likelihood is the view-specific density of held-out
    scores of each class at each view (:class:`activeclass.models.ScoreKDE`, bandwidth and
    class-level floor chosen by held-out log-loss in the midway geometry) as a self-consistent
    model (:class:`activeclass.models.EmpiricalScoreModel`): the planner's outcomes are the
    held-out scores weighted by the density itself, so its gains are exact mutual informations
    of the model that updates the belief, and its held-out rows (``cv_ll``, ``test_ll``) are
    the model's own.
``kde-pixels``, ``kde-hog`` (``score-kde``, opt-in)
    The same density with the held-out scores as Monte Carlo samples
    (:class:`~activeclass.models.SoftScoreModel`): not self-consistent (superseded by
    ``ekde-*``).
``templates-wpixels`` (``pose-templates``)
    Pose-aware templates (:class:`activeclass.models.PoseTemplates`) on whitened 32 x 32 pixel
    PCA, interpolated between training yaws.
``confusion``, ``kernel`` (the hard tables of the same names)
    The hard-label 1-NN tables of :mod:`~activeclass.experiments.multiview.model` (baseline).

Candidates whose descriptor reads colour (``colour``, ``hog-rgb``) are fitted only on images
with colour; on a grayscale set they are skipped with that reason.

Every candidate gives held-out log-likelihoods of the training images at every view
(``cv_ll``) from folds that hold out a view between two training views (alternate yaws for
the classifiers, leave-one-view-out interpolation for the templates, the cell of the two
neighbouring views for the densities), and the same for the test images (``test_ll``,
reported, never used to choose). :mod:`~activeclass.experiments.multiview.selection` scores
them and chooses one.
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidArgument
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.classifiers import (
    _full_scores,
    heldout_scores,
    make_classifier,
)
from activeclass.models.empirical import EmpiricalScoreModel
from activeclass.models.scorelik import PosteriorRatio, fit_score_kde, fit_tau
from activeclass.models.softscore import SoftScoreModel
from activeclass.models.templates import fit_templates, sequence_grid
from activeclass.observation import TabularModel

__all__ = [
    "CANDIDATES",
    "Candidate",
    "CandidateSpec",
    "TrainData",
    "candidate",
    "default_candidates",
    "fit_candidate",
    "register_candidate",
]


@dataclass(frozen=True, eq=False)
class TrainData:
    """Training and test descriptors of one split (descriptor name -> arrays).

    Attributes
    ----------
    train_x, test_x : dict of str to ndarray of shape (n, D)
    label, view : ndarray of int, shape (n_train,)
    sequence : ndarray of str, shape (n_train,)
    yaw : ndarray of shape (n_train,)
    test_view : ndarray of int, shape (n_test,)
    n_classes, n_views : int
    offset : float
        Where test views sit between training views (1/2 for the sparse split).
    colour : bool
        Whether the training images have colour.
    """

    train_x: dict[str, NDArray[np.float64]]
    test_x: dict[str, NDArray[np.float64]]
    label: NDArray[np.intp]
    view: NDArray[np.intp]
    sequence: NDArray[np.str_]
    yaw: NDArray[np.float64]
    test_view: NDArray[np.intp]
    n_classes: int
    n_views: int
    offset: float
    colour: bool = False


@dataclass(frozen=True, eq=False)
class Candidate:
    """A fitted candidate (see the module docstring).

    Attributes
    ----------
    name : str
    tau : float
        Tempering exponent (1 for the hard tables).
    cv_ll : ndarray of shape (n_cv, M, C)
        Held-out log-likelihoods (``tau`` applied) of held-out training images.
    cv_label, cv_view : ndarray of int, shape (n_cv,)
    cv_group : ndarray of str, shape (n_cv,)
        The training sequence of each held-out row (the held-out replays' instances).
    test_obs : ndarray
        Outcome of every test image: ``(n_test, D)`` scores or ``(n_test,)`` labels.
    test_ll : ndarray of shape (n_test, M, C)
    model : SoftScoreModel or TabularModel
        Known-pose observation model.
    table : ndarray of shape (M, O, C) or None
        The likelihood table of a hard candidate.
    params : dict
    cv_obs : ndarray or None
        The held-out outcomes of the ``cv_ll`` rows, when the model scores them as held out (an
        :class:`EmpiricalScoreModel`'s atoms); ``None`` otherwise.
    """

    name: str
    tau: float
    cv_ll: NDArray[np.float64]
    cv_label: NDArray[np.intp]
    cv_view: NDArray[np.intp]
    cv_group: NDArray[np.str_]
    test_obs: NDArray[Any]
    test_ll: NDArray[np.float64]
    model: Any
    table: NDArray[np.float64] | None
    params: dict[str, float]
    cv_obs: NDArray[Any] | None = None

    def soft(self, pose: str) -> Any:
        """The soft model (a :class:`SoftScoreModel` or an :class:`EmpiricalScoreModel`) for
        ``pose`` (``known`` or ``unknown``)."""
        m = self.model
        return m if pose == "known" else m.with_pose(pose)

    def retempered(self, tau: float) -> Candidate:
        """The same fit with tempering exponent ``tau``: the model, ``cv_ll`` and ``test_ll``
        (a hard table, whose likelihood is counted, is returned as it is)."""
        if self.table is not None or tau == self.tau:
            return self
        model = self.model.with_tau(tau)
        if isinstance(model, EmpiricalScoreModel):  # its normalizer depends on tau
            assert self.cv_obs is not None  # set by the fit of every empirical model
            cv_ll, test_ll = _model_rows(model, self.cv_obs), _model_rows(model, self.test_obs)
        else:
            cv_ll, test_ll = self.cv_ll * (tau / self.tau), self.test_ll * (tau / self.tau)
        return dataclasses.replace(
            self,
            tau=float(tau),
            cv_ll=cv_ll,
            test_ll=test_ll,
            model=model,
            params={**self.params, "tau": float(tau)},
        )


def _window(offset: float) -> tuple[int, ...]:
    """The training views around view ``m``, as offsets: ``m`` and ``m + 1`` when test views
    sit between them, ``m`` alone otherwise."""
    return (0, 1) if offset > 0 else (0,)


def _cell_pool(
    label: NDArray[np.intp], view: NDArray[np.intp], c: int, m: int, offset: float, n_views: int
) -> NDArray[np.intp]:
    """Rows of class ``c`` at the training views around view ``m`` (:func:`_window`), or all of
    the class's rows when there are none."""
    mine = label == c
    near = [(m + k) % n_views for k in _window(offset)]
    pool = np.flatnonzero(mine & np.isin(view, near))
    return pool if pool.size else np.flatnonzero(mine)


def _samples_from_heldout(
    scores: NDArray[np.float64],
    label: NDArray[np.intp],
    view: NDArray[np.intp],
    n_classes: int,
    n_views: int,
    n_samples: int,
    offset: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """``(M, C, S, D)``: held-out scores of class ``c`` at the training views around view ``m``."""
    out = np.empty((n_views, n_classes, n_samples, scores.shape[1]))
    for c in range(n_classes):
        for m in range(n_views):
            pool = _cell_pool(label, view, c, m, offset, n_views)
            out[m, c] = scores[rng.choice(pool, size=n_samples)]
    return out


#: ``fit(spec, data, *, n_samples, tau, rng) -> Candidate``
FitFunction = Callable[..., "Candidate"]


@dataclass(frozen=True)
class CandidateSpec:
    """One candidate model: what it reads, what its likelihood is, how it is fitted.

    Attributes
    ----------
    name : str
        The name in configs, reports and ``--candidates``.
    descriptor : str
        The image descriptor its fit reads (``data.train_x[descriptor]``); a run computes
        every descriptor its candidates name, once per split.
    likelihood : str
        The likelihood family (``posterior-ratio``, ``score-kde``, ``pose-templates``, or a
        hard table of :data:`~activeclass.experiments.multiview.model.MODELS`), as reported.
    fit : callable
        ``fit(spec, data, *, n_samples, tau, rng) -> Candidate``: fits on ``data``'s training
        images only and scores its test images (see :func:`fit_candidate`).
    default : bool, default True
        Whether a run fits it unless its config names the candidates.
    classifier : str, default "logreg"
        The classifier of the score models
        (:data:`~activeclass.experiments.multiview.classifiers.CLASSIFIERS`); the templates and
        hard tables ignore it.
    """

    name: str
    descriptor: str
    likelihood: str
    fit: FitFunction
    default: bool = True
    classifier: str = "logreg"

    @property
    def needs_colour(self) -> bool:
        """Whether a part of its descriptor reads colour (fitted on colour images only)."""
        from activeclass.experiments.multiview.descriptors import make_descriptor

        parts = self.descriptor.split("+")
        return any(make_descriptor(p).needs_colour for p in parts)


def fit_candidate(
    spec: CandidateSpec | str,
    data: TrainData,
    *,
    n_samples: int,
    tau: float | None,
    rng: np.random.Generator,
) -> Candidate:
    """Fit a candidate on the training data and score the test images.

    Parameters
    ----------
    spec : CandidateSpec or str
        A spec or a name in :data:`CANDIDATES`.
    data : TrainData
        Must hold the spec's descriptor.
    n_samples : int
        Outcome samples per (view, class) of the soft models.
    tau : float or None
        Tempering exponent of the soft models; ``None`` fits it (:func:`fit_tau`).
    rng : numpy.random.Generator
    """
    sp = candidate(spec) if isinstance(spec, str) else spec
    return sp.fit(sp, data, n_samples=n_samples, tau=tau, rng=rng)


def _fit_posterior_ratio(
    spec: CandidateSpec,
    data: TrainData,
    *,
    n_samples: int,
    tau: float | None,
    rng: np.random.Generator,
) -> Candidate:
    c_n, m_n = data.n_classes, data.n_views
    reg, temp, cv, test_obs = _classifier_scores(data, spec.descriptor, spec.classifier)
    prior = np.bincount(data.label, minlength=c_n) / len(data.label)
    lik = PosteriorRatio(temp, np.log(np.maximum(prior, 1e-12)), m_n)
    cv_ll1 = lik.log_likelihood_all(cv)[:, 0, :]
    t = _tau(tau, cv_ll1, data.label, data.sequence, rng)
    samples = _samples_from_heldout(
        cv, data.label, data.view, c_n, m_n, n_samples, data.offset, rng
    )
    model = SoftScoreModel(lik, samples, tau=t)
    return Candidate(
        spec.name,
        t,
        t * lik.log_likelihood_all(cv),
        data.label,
        data.view,
        data.sequence,
        test_obs,
        t * lik.log_likelihood_all(test_obs),
        model,
        None,
        {"C": reg, "temperature": temp, "tau": t},
    )


def _fit_templates(
    spec: CandidateSpec,
    data: TrainData,
    *,
    n_samples: int,
    tau: float | None,
    rng: np.random.Generator,
) -> Candidate:
    c_n, m_n = data.n_classes, data.n_views
    desc = spec.descriptor
    grid, gcls, names = sequence_grid(
        data.train_x[desc],
        data.label,
        data.view,
        data.sequence,
        n_classes=c_n,
        n_views=m_n,
    )
    tf = fit_templates(
        grid,
        gcls,
        n_classes=c_n,
        offset=data.offset,
        n_samples=n_samples,
        rng=rng,
        names=names,
    )
    own = tf.cv_log_lik[np.arange(len(tf.cv_label)), tf.cv_view]
    t = _tau(tau, own, tf.cv_label, tf.cv_group, rng)
    model = SoftScoreModel(tf.templates, tf.samples, tau=t, sample_log_lik=tf.sample_log_lik)
    xt = data.test_x[desc]
    return Candidate(
        spec.name,
        t,
        t * tf.cv_log_lik,
        tf.cv_label,
        tf.cv_view,
        tf.cv_group.astype(str),
        xt,
        t * tf.templates.log_likelihood_all(xt),
        model,
        None,
        {"temperature": tf.templates.temperature, "tau": t},
    )


def _fit_table(
    spec: CandidateSpec,
    data: TrainData,
    *,
    n_samples: int,
    tau: float | None,
    rng: np.random.Generator,
) -> Candidate:
    """A hard-label 1-NN table (``spec.likelihood`` is its kind in ``model.MODELS``)."""
    c_n, m_n = data.n_classes, data.n_views
    kind = spec.likelihood
    x, xt = data.train_x[spec.descriptor], data.test_x[spec.descriptor]
    rec = mvm.cross_validate(
        x, data.label, data.view, data.sequence, data.yaw, n_classes=c_n, n_views=m_n
    )
    fit = mvm.fit_model(kind, rec, n_classes=c_n, n_views=m_n)
    # held-out rows: the table fitted on one fold, read at the other fold's outcomes
    cv_ll = np.empty((len(rec.label), m_n, c_n))
    for f in (0, 1):
        tab = mvm.likelihood_table(
            kind, rec, n_classes=c_n, n_views=m_n, mask=rec.fold == f, **fit.params
        )
        ev = rec.fold != f
        cv_ll[ev] = np.log(tab[:, rec.pred[ev], :]).transpose(1, 0, 2)
    pred = np.argmin(mvm.class_distances(x, data.label, xt, c_n), axis=1).astype(np.intp)
    return Candidate(
        spec.name,
        1.0,
        cv_ll,
        rec.label,
        rec.view,
        data.sequence,
        pred,
        np.log(fit.likelihood[:, pred, :]).transpose(1, 0, 2),
        TabularModel(fit.likelihood),
        fit.likelihood,
        dict(fit.params),
    )


def _classifier_scores(
    data: TrainData, desc: str, classifier: str
) -> tuple[float, float, NDArray[np.float64], NDArray[np.float64]]:
    """Regularization and temperature chosen by held-out log-loss, the held-out scores of the
    training images (alternate-yaw folds) and the full fit's scores of the test images.

    Computed once per (data, descriptor, classifier): the ``posterior-ratio`` and density
    candidates of one classifier share them."""
    memo = _SCORES.setdefault(data, {})
    key = (desc, classifier)
    if key not in memo:
        memo[key] = _classifier_scores_uncached(data, desc, classifier)
    return memo[key]


#: Per-split memo of :func:`_classifier_scores` (dropped with the split's data).
_SCORES: weakref.WeakKeyDictionary[
    TrainData,
    dict[tuple[str, str], tuple[float, float, NDArray[np.float64], NDArray[np.float64]]],
] = weakref.WeakKeyDictionary()


def _classifier_scores_uncached(
    data: TrainData, desc: str, classifier: str
) -> tuple[float, float, NDArray[np.float64], NDArray[np.float64]]:
    x, xt = data.train_x[desc], data.test_x[desc]
    fold = mvm._folds(data.sequence, data.yaw)
    held = heldout_scores(classifier, x, data.label, fold, n_classes=data.n_classes)
    clf = make_classifier(classifier, held.reg, n_train=len(x)).fit(x, data.label)
    return held.reg, held.temperature, held.scores, _full_scores(clf, xt, data.n_classes)


def _model_rows(model: Any, outcomes: NDArray[Any]) -> NDArray[np.float64]:
    """``(B, M, C)``: the known-pose model's log-likelihood rows of ``outcomes`` at every view
    (what its belief update uses)."""
    m_n = model.n_views
    return np.stack(
        [
            model.log_likelihood(np.full(len(outcomes), m, dtype=np.intp), outcomes)
            for m in range(m_n)
        ],
        axis=1,
    )


def _fit_score_kde(
    spec: CandidateSpec,
    data: TrainData,
    *,
    n_samples: int,
    tau: float | None,
    rng: np.random.Generator,
) -> Candidate:
    """The view-specific density of held-out scores (:class:`ScoreKDE`); its outcome samples
    are the held-out points of each cell, used in turn (no resampling noise), scored by the
    density of the other points. The ``empirical-score-kde`` likelihood: the self-consistent
    :class:`~activeclass.models.EmpiricalScoreModel` of the same density."""
    c_n, m_n = data.n_classes, data.n_views
    reg, temp, cv, test_obs = _classifier_scores(data, spec.descriptor, spec.classifier)
    fit = fit_score_kde(
        cv,
        data.label,
        data.view,
        n_classes=c_n,
        n_views=m_n,
        temperature=temp,
        window=_window(data.offset),
    )
    kde = fit.kde
    loo = kde.log_likelihood_points()  # (n, M, C)
    own_ll = fit.cv_log_lik[np.arange(len(cv)), data.view]
    t = _tau(tau, own_ll, data.label, data.sequence, rng)
    params = {"C": reg, "temperature": temp, "bandwidth": kde.bandwidth, "floor": kde.floor}
    if spec.likelihood == "empirical-score-kde":
        emp = EmpiricalScoreModel(kde, kde.points, loo, tau=t)
        # the model's own rows: an atom (every training image's held-out score) is scored by
        # its leave-one-out row, a test image by the density, both with the model's normalizer
        return Candidate(
            spec.name, t, _model_rows(emp, cv), data.label, data.view, data.sequence,
            test_obs, _model_rows(emp, test_obs), emp, None, {**params, "tau": t}, cv,
        )  # fmt: skip
    pick = np.empty((m_n, c_n, n_samples), dtype=np.intp)
    for c in range(c_n):
        for m in range(m_n):
            pool = _cell_pool(data.label, data.view, c, m, data.offset, m_n)
            pick[m, c] = pool[np.arange(n_samples) % pool.size]
    model = SoftScoreModel(kde, cv[pick], tau=t, sample_log_lik=loo[pick])
    return Candidate(
        spec.name, t, t * fit.cv_log_lik, data.label, data.view, data.sequence, test_obs,
        t * kde.log_likelihood_all(test_obs), model, None, {**params, "tau": t},
    )  # fmt: skip


def _tau(
    tau: float | None,
    ll: NDArray[np.float64],
    label: NDArray[np.intp],
    groups: NDArray[Any],
    rng: np.random.Generator,
) -> float:
    if tau is not None:
        return float(tau)
    return fit_tau(ll, label, groups, k=3, rng=rng)


#: The candidate registry, in the order they are listed and fitted by default.
CANDIDATES: dict[str, CandidateSpec] = {}


def register_candidate(spec: CandidateSpec, *, overwrite: bool = False) -> CandidateSpec:
    """Add a candidate to :data:`CANDIDATES` (refused for a name already there unless
    ``overwrite``); returns it."""
    if not isinstance(spec, CandidateSpec):
        raise InvalidArgument(f"spec: expected a CandidateSpec, got {type(spec).__name__}")
    if spec.name in CANDIDATES and not overwrite:
        raise InvalidArgument(f"candidate {spec.name!r} is already registered")
    CANDIDATES[spec.name] = spec
    return spec


def candidate(name: str) -> CandidateSpec:
    """The registered candidate ``name`` (``InvalidArgument`` naming the known ones)."""
    if name not in CANDIDATES:
        raise InvalidArgument(f"candidate: expected one of {list(CANDIDATES)}, got {name!r}")
    return CANDIDATES[name]


def default_candidates() -> tuple[str, ...]:
    """The candidates a run fits unless its config names them (``default=True``)."""
    return tuple(name for name, spec in CANDIDATES.items() if spec.default)


# The default list is one list for every data set: each (descriptor, classifier) once with
# the view-independent likelihood and once with the self-consistent view-specific density, the
# templates and the hard tables; colour ones are skipped on grayscale sets. ``kde-*`` (not
# self-consistent, superseded by ``ekde-*``) are opt-in.
_PHL = "pixels+hog+lbp"
_HC = "hog+colour"
for _spec in (
    CandidateSpec("templates-wpixels", "wpixels", "pose-templates", _fit_templates),
    CandidateSpec("kde-pixels", "pixels", "score-kde", _fit_score_kde, default=False),
    CandidateSpec("kde-hog", "hog", "score-kde", _fit_score_kde, default=False),
    CandidateSpec("ekde-pixels", "pixels", "empirical-score-kde", _fit_score_kde),
    CandidateSpec("ekde-hog", "hog", "empirical-score-kde", _fit_score_kde),
    CandidateSpec(
        f"ekde-klogreg-{_PHL}", _PHL, "empirical-score-kde", _fit_score_kde,
        classifier="kernel-logreg",
    ),
    CandidateSpec(f"ekde-logreg-{_HC}", _HC, "empirical-score-kde", _fit_score_kde),
    CandidateSpec("logreg-pixels", "pixels", "posterior-ratio", _fit_posterior_ratio),
    CandidateSpec("logreg-hog", "hog", "posterior-ratio", _fit_posterior_ratio),
    CandidateSpec(
        f"klogreg-{_PHL}", _PHL, "posterior-ratio", _fit_posterior_ratio,
        classifier="kernel-logreg",
    ),
    CandidateSpec(f"logreg-{_HC}", _HC, "posterior-ratio", _fit_posterior_ratio),
    CandidateSpec("confusion", "pixels", "confusion", _fit_table),
    CandidateSpec("kernel", "pixels", "kernel", _fit_table),
):  # fmt: skip
    register_candidate(_spec)
