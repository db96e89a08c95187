"""The paper's baseline segmentation: peak detection + k-means (Algorithm 3)."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.signal import find_peaks
from sklearn.cluster import KMeans

from .._validation import check_int, check_random_state
from .base import BaseSegmenter

__all__ = ["PeakKMeansSegmenter", "peak_signal"]


def peak_signal(y: np.ndarray) -> tuple[np.ndarray, float]:
    """The signal whose peaks Algorithm 3 looks for, and the height threshold.

    For ``D = 1`` this is the paper exactly: ``abs(y)`` and ``height = std(y)``.
    For ``D > 1``, "abs" becomes the Euclidean norm of the centred signal,
    ``a_t = ‖y_t − ȳ‖``, and the height its root mean square
    ``sqrt(Σ_d var(y_d))`` — both reduce to the 1-D rule's spread (``std(y)``) for ``D = 1``.

    Parameters
    ----------
    y : ndarray of shape (T, D)
    """
    if y.shape[1] == 1:
        return np.abs(y[:, 0]), float(np.std(y[:, 0]))
    centred = y - y.mean(axis=0)
    return np.linalg.norm(centred, axis=1), float(np.sqrt(np.sum(np.var(y, axis=0))))


class PeakKMeansSegmenter(BaseSegmenter):
    """The paper's Algorithm 3: ``find_peaks(abs(y), height=std(y))``, then ``KMeans`` on ``y[peaks]``.

    Change points and per-step labels are derived from the clustered peaks by the
    nearest-peak rule: every step takes the cluster of the peak closest to it in time
    (the earlier one on a tie), so a change point lies midway between two consecutive
    peaks of different clusters. Steps of a recording without peaks all get one extra
    state. For ``D > 1`` see :func:`~segpromp.segmentation.peaks.peak_signal` for what "abs" becomes; k-means then
    clusters the ``D``-dimensional values ``y[peaks]``. With several recordings the
    peaks of all recordings are clustered together, so labels agree across recordings.

    Parameters
    ----------
    n_clusters : int
        Number of k-means clusters. With fewer distinct peak values than that, as
        many clusters as distinct values are used.
    random_state : None, int or RandomState
        Seed of k-means.

    Attributes
    ----------
    peaks_ : ndarray of int, or list of them
        Peak indices (one array per recording for a list).
    peak_labels_ : ndarray of int, or list of them
        The k-means cluster of each peak.
    n_clusters_ : int
        Number of clusters actually used.
    change_points_, labels_, segments_, n_recordings_, n_states_
        See :class:`~segpromp.segmentation.base.BaseSegmenter`.
    """

    _per_recording_attributes = ("peaks_", "peak_labels_")

    def __init__(self, n_clusters: int = 3, random_state: Any = None):
        self.n_clusters = n_clusters
        self.random_state = random_state

    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        n_clusters = check_int(self.n_clusters, "n_clusters", minimum=1)
        rng = check_random_state(self.random_state)
        peaks = []
        for y in recordings:
            signal, height = peak_signal(y)
            peaks.append(find_peaks(signal, height=height)[0])
        values = np.concatenate([y[p] for y, p in zip(recordings, peaks)])
        n_distinct = len(np.unique(values, axis=0)) if values.size else 0
        self.n_clusters_ = min(n_clusters, n_distinct)
        if self.n_clusters_ >= 1:
            km = KMeans(n_clusters=self.n_clusters_, random_state=rng.randint(np.iinfo(np.int32).max))
            flat = km.fit_predict(values).astype(np.intp)
        else:
            flat = np.zeros(0, dtype=np.intp)
        peak_labels = np.split(flat, np.cumsum([p.size for p in peaks])[:-1])
        labels = []
        for y, p, lab in zip(recordings, peaks, peak_labels):
            if p.size == 0:
                labels.append(np.full(y.shape[0], self.n_clusters_, dtype=np.intp))
                continue
            # nearest peak in time; midpoints between consecutive peaks split the steps
            mids = (p[:-1] + p[1:]) // 2 + 1
            labels.append(lab[np.searchsorted(mids, np.arange(y.shape[0]), side="right")])
        self.peaks_, self.peak_labels_ = peaks, peak_labels
        return labels
