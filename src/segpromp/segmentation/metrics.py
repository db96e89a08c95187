"""Segmentation scores, identical to the Time Series Segmentation Benchmark's evaluation.

``covering`` and ``f1_score`` reproduce ``tssb/evaluation.py`` of the TSSB
(Ermshaus et al., after van den Burg & Williams' TCPDBench) for one annotation:
``covering({0: true_cps}, pred_cps, n)`` and
``f_measure({0: true_cps}, pred_cps, margin=int(margin * n))``. They work on segment
intervals instead of Python sets, so they take ``O(S log S)`` time for ``S`` segments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.metrics import adjusted_rand_score as _sk_adjusted_rand

from .._validation import check_finite_array, check_int, check_real
from ..exceptions import ValidationError

__all__ = ["covering", "f1_score", "adjusted_rand"]


def _change_points(cps: Any, n: int, name: str) -> np.ndarray:
    """Integer change points in ``[0, n)``, sorted and unique (like the reference's sets)."""
    array = np.asarray(cps, dtype=np.float64) if np.size(cps) else np.zeros(0)
    array = check_finite_array(array.reshape(-1) if array.ndim == 0 else array, name, ndim=1)
    if np.any(array != np.round(array)):
        raise ValidationError(f"{name} must contain integer indices, got {array.tolist()[:10]}")
    if np.any(array < 0) or np.any(array >= n):
        raise ValidationError(f"{name} must lie in [0, {n}), got values from {array.min()} to {array.max()}")
    return np.unique(array.astype(np.intp))


def covering(true_cps: Any, pred_cps: Any, n: int) -> float:
    """Segmentation covering of the true segments by the predicted ones (Arbeláez et al. 2011, eq. 8).

    Both change-point sets are turned into segments of ``[0, n)`` (0 and ``n`` added);
    ``C = (1/n) Σ_{R ∈ true} |R| · max_{R' ∈ pred} |R ∩ R'| / |R ∪ R'|``.

    Parameters
    ----------
    true_cps, pred_cps : array-like of int
        Change points (first index of each new segment) in ``[0, n)``; 0 and repeats are ignored.
    n : int
        Length of the series.

    Returns
    -------
    float in ``(0, 1]``
    """
    n = check_int(n, "n", minimum=1)
    true_b = np.union1d(_change_points(true_cps, n, "true_cps"), [0, n])
    pred_b = np.union1d(_change_points(pred_cps, n, "pred_cps"), [0, n])
    t_start, t_stop = true_b[:-1], true_b[1:]
    p_start, p_stop = pred_b[:-1], pred_b[1:]
    total = 0.0
    for a, b in zip(t_start, t_stop):
        # predicted segments that overlap [a, b)
        lo = np.searchsorted(p_stop, a, side="right")
        hi = np.searchsorted(p_start, b, side="left")
        c, d = p_start[lo:hi], p_stop[lo:hi]
        inter = np.minimum(b, d) - np.maximum(a, c)
        union = (b - a) + (d - c) - inter
        total += (b - a) * float(np.max(inter / union))
    return total / n


def _true_positives(true_cps: np.ndarray, pred_cps: np.ndarray, margin: int) -> int:
    """Greedy matching of the reference: each true point (ascending) takes its closest free prediction."""
    free = list(pred_cps)
    hits = 0
    for tau in true_cps:
        close = sorted((abs(int(tau) - int(x)), int(x)) for x in free if abs(int(tau) - int(x)) <= margin)
        if close:
            free.remove(close[0][1])
            hits += 1
    return hits


def f1_score(true_cps: Any, pred_cps: Any, n: int, margin: float = 0.01) -> float:
    """F1 of the change points with a tolerance of ``int(margin * n)`` samples (TSSB / TCPDBench).

    Index 0 is added to both sets; a prediction matches at most one true change point
    within the tolerance (greedy, closest first), precision = ``matches / |pred ∪ {0}|``,
    recall = ``matches / |true ∪ {0}|``, ``F1 = 2PR / (P + R)``.

    Parameters
    ----------
    true_cps, pred_cps : array-like of int
        Change points in ``[0, n)``.
    n : int
        Length of the series.
    margin : float
        Tolerance as a fraction of ``n``.
    """
    n = check_int(n, "n", minimum=1)
    margin = check_real(margin, "margin", minimum=0.0, maximum=1.0)
    tol = int(margin * n)
    true_set = np.union1d(_change_points(true_cps, n, "true_cps"), [0])
    pred_set = np.union1d(_change_points(pred_cps, n, "pred_cps"), [0])
    hits = _true_positives(true_set, pred_set, tol)
    precision = hits / pred_set.size
    recall = hits / true_set.size
    return 2.0 * precision * recall / (precision + recall)


def adjusted_rand(true_labels: Any, pred_labels: Any) -> float:
    """Adjusted Rand index of two per-step state labelings (1 = identical up to renaming)."""
    a, b = np.asarray(true_labels), np.asarray(pred_labels)
    if a.ndim != 1 or b.ndim != 1 or a.size == 0:
        raise ValidationError(
            f"true_labels and pred_labels must be non-empty 1-D arrays, got shapes {a.shape} and {b.shape}"
        )
    if a.shape != b.shape:
        raise ValidationError(f"true_labels and pred_labels must have the same length, got {a.size} and {b.size}")
    return float(_sk_adjusted_rand(a, b))
