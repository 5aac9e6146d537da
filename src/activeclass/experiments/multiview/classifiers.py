"""Classifiers on image descriptors, chosen and calibrated on the training split only.

Two classifiers by name (:data:`CLASSIFIERS`, scikit-learn, an optional dependency):

``logreg``
    Multinomial logistic regression on standardized descriptors (linear).
``kernel-logreg``
    The same on random features of a Gaussian (RBF) kernel (:class:`sklearn.kernel_approximation.Nystroem`,
    ``gamma = 1 / D`` on standardized descriptors, at most 400 components, seeded): a kernel
    classifier whose fit stays linear in the number of images.

:func:`heldout_scores` chooses the regularization on the training folds (alternate yaws of each
sequence: a held-out image sits between two training views, at twice the test gap), fits the
temperature of the held-out scores and returns them: the outcome samples and calibration of a
score model. :func:`single_view_accuracy` reports a descriptor and classifier's single-view
accuracy on the training folds (the number to choose by) and on the test images (to report;
never to choose by). :func:`descriptor_table` does it for every (descriptor, classifier) of a
split.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import log_softmax

from activeclass.errors import InvalidProblem
from activeclass.models.scorelik import classifier_scores, fit_temperature

__all__ = [
    "CLASSIFIERS",
    "C_GRID",
    "KERNEL_C_GRID",
    "HeldOutScores",
    "descriptor_table",
    "heldout_scores",
    "make_classifier",
    "single_view_accuracy",
]

#: Classifier names accepted by :func:`make_classifier`.
CLASSIFIERS = ("logreg", "kernel-logreg")
#: Inverse regularization strengths of ``logreg`` tried on the training folds.
C_GRID = (0.01, 0.1, 1.0, 10.0)
#: The same for ``kernel-logreg``: its random features need weaker regularization (on both
#: shared sets its fold log-loss fell up to the top of the linear grid, C = 10).
KERNEL_C_GRID = (0.1, 1.0, 10.0, 100.0)
_NYSTROEM_COMPONENTS = 400


def make_classifier(name: str, reg: float, *, n_train: int | None = None) -> Any:
    """An unfitted scikit-learn pipeline ``name`` with inverse regularization ``reg``.

    Parameters
    ----------
    name : {"logreg", "kernel-logreg"}
    reg : float
        ``C`` of the logistic regression.
    n_train : int, optional
        Training-set size (caps the kernel's random features).
    """
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    lr = LogisticRegression(C=reg, max_iter=2000)
    if name == "logreg":
        return make_pipeline(StandardScaler(), lr)
    if name == "kernel-logreg":
        from sklearn.kernel_approximation import Nystroem

        k = _NYSTROEM_COMPONENTS if n_train is None else min(_NYSTROEM_COMPONENTS, n_train)
        return make_pipeline(
            StandardScaler(), Nystroem(kernel="rbf", n_components=k, random_state=0), lr
        )
    raise InvalidProblem(f"classifier: expected one of {list(CLASSIFIERS)}, got {name!r}")


def _full_scores(clf: Any, x: NDArray[np.float64], n_classes: int) -> NDArray[np.float64]:
    """Scores over all ``n_classes`` (a class missing from a fold's training gets log 1e-300)."""
    s = classifier_scores(clf, x)
    out = np.full((len(x), n_classes), np.log(1e-300))
    out[:, np.asarray(clf.classes_, dtype=np.intp)] = s
    return out


@dataclass(frozen=True)
class HeldOutScores:
    """A classifier chosen on the training folds, and its held-out scores.

    Attributes
    ----------
    name : str
    reg : float
        The chosen ``C``.
    temperature : float
        Fitted on the held-out scores.
    scores : ndarray of shape (n_train, C)
        Held-out scores of every training image (its fold left out).
    logloss, accuracy : float
        Single-view held-out log-loss (temperature applied) and accuracy of the chosen ``C``.
    grid : tuple of (float, float)
        ``(C, held-out log-loss)`` of every ``C`` tried.
    """

    name: str
    reg: float
    temperature: float
    scores: NDArray[np.float64]
    logloss: float
    accuracy: float
    grid: tuple[tuple[float, float], ...]


def heldout_scores(
    name: str,
    x: NDArray[np.float64],
    label: NDArray[np.intp],
    fold: NDArray[np.intp],
    *,
    n_classes: int,
    grid: Sequence[float] | None = None,
) -> HeldOutScores:
    """Choose ``C`` by held-out log-loss over ``fold`` (0/1 per training image); ``grid``
    default :data:`C_GRID` (:data:`KERNEL_C_GRID` for ``kernel-logreg``).

    Raises
    ------
    InvalidProblem
        When a fold is empty (every sequence needs two training images).
    """
    y = np.asarray(label, dtype=np.intp)
    f = np.asarray(fold, dtype=np.intp)
    if not ((f == 0).any() and (f == 1).any()):
        raise InvalidProblem("fold: both folds need training images")
    rows = np.arange(len(y))
    best: HeldOutScores | None = None
    tried = []
    if grid is None:
        grid = KERNEL_C_GRID if name == "kernel-logreg" else C_GRID
    for reg in grid:
        cv = np.empty((len(y), n_classes))
        for k in (0, 1):
            tr, te = f != k, f == k
            clf = make_classifier(name, reg, n_train=int(tr.sum())).fit(x[tr], y[tr])
            cv[te] = _full_scores(clf, x[te], n_classes)
        temp = fit_temperature(cv, y)
        lp = log_softmax(cv / temp, axis=1)
        loss = -float(np.mean(lp[rows, y]))
        tried.append((float(reg), loss))
        if best is None or loss < best.logloss:
            acc = float(np.mean(lp.argmax(axis=1) == y))
            best = HeldOutScores(name, float(reg), temp, cv, loss, acc, ())
    assert best is not None
    return HeldOutScores(
        best.name,
        best.reg,
        best.temperature,
        best.scores,
        best.logloss,
        best.accuracy,
        tuple(tried),
    )


def single_view_accuracy(
    name: str,
    train_x: NDArray[np.float64],
    label: NDArray[np.intp],
    fold: NDArray[np.intp],
    test_x: NDArray[np.float64],
    test_label: NDArray[np.intp],
    *,
    n_classes: int,
) -> dict[str, float]:
    """Training-fold and test single-view accuracy of classifier ``name`` on a descriptor.

    ``C`` is chosen on the training folds only; the test accuracy is of the classifier refitted
    on every training image with that ``C``. Returns ``reg``, ``cv_logloss``, ``cv_accuracy``,
    ``test_logloss`` (temperature from the folds) and ``test_accuracy``.
    """
    held = heldout_scores(name, train_x, label, fold, n_classes=n_classes)
    clf = make_classifier(name, held.reg, n_train=len(train_x)).fit(train_x, label)
    lp = log_softmax(_full_scores(clf, test_x, n_classes) / held.temperature, axis=1)
    ty = np.asarray(test_label, dtype=np.intp)
    return {
        "reg": held.reg,
        "cv_logloss": held.logloss,
        "cv_accuracy": held.accuracy,
        "test_logloss": -float(np.mean(lp[np.arange(len(ty)), ty])),
        "test_accuracy": float(np.mean(lp.argmax(axis=1) == ty)),
    }


def descriptor_table(
    manifest: Any,
    split: Any,
    descriptors: Sequence[str],
    classifiers: Sequence[str] = ("logreg",),
) -> Any:
    """Single-view accuracy of every (descriptor, classifier) on one split, as a DataFrame.

    Descriptors that need colour are left out of a grayscale image set
    (:func:`~activeclass.experiments.multiview.descriptors.descriptors_for`). Columns:
    ``descriptor, classifier, n_features, reg, cv_logloss, cv_accuracy, test_logloss,
    test_accuracy, seconds`` (``cv_*`` on the training folds: choose by these; ``test_*`` on
    the test images: report only).

    Parameters
    ----------
    manifest : Manifest
    split : Split
        From :func:`~activeclass.experiments.multiview.splits.make_split`.
    """
    import pandas as pd

    from activeclass.experiments.multiview.datasets import load_images
    from activeclass.experiments.multiview.descriptors import descriptors_for, make_descriptor
    from activeclass.experiments.multiview.model import _folds

    t = manifest.table
    classes = sorted(set(t["label"].to_numpy()[split.train].tolist()))
    cidx = {c: i for i, c in enumerate(classes)}
    paths = t["path"].to_numpy()
    train_imgs = load_images(paths[split.train], rows=split.train)
    test_imgs = load_images(paths[split.test], rows=split.test)
    y = np.array([cidx[c] for c in t["label"].to_numpy()[split.train]], dtype=np.intp)
    ty = np.array([cidx.get(c, -1) for c in t["label"].to_numpy()[split.test]], dtype=np.intp)
    fold = _folds(
        t["sequence"].to_numpy()[split.train].astype(str), t["view_deg"].to_numpy()[split.train]
    )
    rows = []
    for name in descriptors_for(descriptors, train_imgs):
        t0 = time.perf_counter()
        d = make_descriptor(name).fit(train_imgs)
        x, xt = d.transform(train_imgs), d.transform(test_imgs)
        t_desc = time.perf_counter() - t0
        for clf in classifiers:
            t1 = time.perf_counter()
            res = single_view_accuracy(
                clf, x, y, fold, xt[ty >= 0], ty[ty >= 0], n_classes=len(classes)
            )
            rows.append(
                {
                    "descriptor": name,
                    "classifier": clf,
                    "n_features": int(x.shape[1]),
                    **res,
                    "seconds": t_desc + time.perf_counter() - t1,
                }
            )
    return pd.DataFrame(rows)
