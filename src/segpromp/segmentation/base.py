"""The common segmenter contract and helpers shared by every segmenter.

A segmentation of a recording of ``T`` steps is described three equivalent ways:

* ``labels`` — an ``(T,)`` integer state per step; recurring states share a label;
* ``change_points`` — sorted indices of the first sample of each new segment,
  strictly inside ``(0, T)`` (the Time Series Segmentation Benchmark convention);
* ``segments`` — ``[(start, stop, label), ...]``, half-open, covering ``[0, T)``.

Segmenters derive the last two from the first, so they are always consistent.
"""

from __future__ import annotations

import heapq
import warnings
from abc import ABCMeta, abstractmethod
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from .._validation import check_change_points, check_int, check_labels, check_recordings

__all__ = [
    "BaseSegmenter",
    "labels_to_change_points",
    "labels_to_segments",
    "change_points_to_labels",
    "merge_short_segments",
    "relabel_in_order_of_appearance",
]


def labels_to_change_points(labels: Any) -> np.ndarray:
    """Indices where the label changes: the first sample of every new segment.

    Parameters
    ----------
    labels : array-like of int, shape (T,)

    Returns
    -------
    ndarray of int
        Sorted, strictly inside ``(0, T)``.
    """
    lab = check_labels(labels)
    return (np.flatnonzero(lab[1:] != lab[:-1]) + 1).astype(np.intp)


def labels_to_segments(labels: Any) -> list[tuple[int, int, int]]:
    """Half-open runs ``[(start, stop, label), ...]`` of constant label covering ``[0, T)``."""
    lab = check_labels(labels)
    bounds = np.concatenate([[0], labels_to_change_points(lab), [lab.size]])
    return [(int(a), int(b), int(lab[a])) for a, b in zip(bounds[:-1], bounds[1:])]


def change_points_to_labels(change_points: Any, n: int) -> np.ndarray:
    """Per-step labels ``0, 1, 2, ...``: one new label per segment (no recurring states).

    Parameters
    ----------
    change_points : array-like of int
        Sorted, strictly inside ``(0, n)``.
    n : int
        Number of steps ``T``.
    """
    n = check_int(n, "n", minimum=1)
    cps = check_change_points(change_points, n)
    labels = np.zeros(n, dtype=np.intp)
    labels[cps] = 1
    return np.cumsum(labels).astype(np.intp)


def relabel_in_order_of_appearance(labels: Any) -> np.ndarray:
    """Rename states ``0, 1, 2, ...`` in the order they first occur (a new array)."""
    lab = check_labels(labels)
    _, first, inverse = np.unique(lab, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.intp)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return rank[inverse.reshape(-1)]


def merge_short_segments(labels: Any, min_duration: int) -> np.ndarray:
    """Give every run shorter than ``min_duration`` steps the label of a neighbouring run.

    Runs are processed shortest first; a short run takes the label of its longer
    neighbour (the left one on a tie), and equal neighbours then fuse into one run, so
    the result has no run shorter than ``min_duration`` unless the whole recording is.
    Returns a new array (the input is not modified). Cost ``O(R log R)`` for ``R`` runs.

    Parameters
    ----------
    labels : array-like of int, shape (T,)
    min_duration : int
        Minimum run length in steps (``<= 1`` leaves the labels unchanged).
    """
    lab = check_labels(labels)
    min_duration = check_int(min_duration, "min_duration", minimum=0)
    bounds = np.concatenate([[0], labels_to_change_points(lab), [lab.size]])
    starts = bounds[:-1].copy()
    length = np.diff(bounds)
    state = lab[starts].copy()
    n_runs = starts.size
    prev = np.arange(n_runs) - 1
    nxt = np.arange(n_runs) + 1
    nxt[-1] = -1
    alive = np.ones(n_runs, dtype=bool)

    def absorb(keep: int, gone: int) -> None:
        # run `gone` (adjacent to `keep`) disappears into `keep`
        length[keep] += length[gone]
        starts[keep] = min(starts[keep], starts[gone])
        alive[gone] = False
        if prev[gone] == keep:
            nxt[keep] = nxt[gone]
            if nxt[gone] >= 0:
                prev[nxt[gone]] = keep
        else:
            prev[keep] = prev[gone]
            if prev[gone] >= 0:
                nxt[prev[gone]] = keep

    heap = [(int(length[i]), int(starts[i]), i) for i in range(n_runs) if length[i] < min_duration]
    heapq.heapify(heap)
    while heap:
        size, _, i = heapq.heappop(heap)
        if not alive[i] or size != length[i]:
            continue  # stale entry
        left, right = int(prev[i]), int(nxt[i])
        if left < 0 and right < 0:
            break  # a single run: nothing to merge with
        if right < 0 or (left >= 0 and length[left] >= length[right]):
            target = left
        else:
            target = right
        state[i] = state[target]
        absorb(target, i)
        for other in (int(prev[target]), int(nxt[target])):
            if other >= 0 and state[other] == state[target]:
                absorb(target, other)
        if length[target] < min_duration:
            heapq.heappush(heap, (int(length[target]), int(starts[target]), target))

    out = np.empty_like(lab)
    for i in np.flatnonzero(alive):
        out[starts[i] : starts[i] + length[i]] = state[i]
    return out


class BaseSegmenter(BaseEstimator, metaclass=ABCMeta):
    """Common contract of every segmenter.

    ``fit(X)`` takes one recording (``(T,)`` or ``(T, D)``) or a list of recordings
    (or an ``(N, T, D)`` array) and returns ``self``. Subclasses implement
    ``_fit_labels``, which gets every recording at once (as ``(T_i, D)`` float64
    arrays) and returns one integer label array per recording, the same label meaning
    the same state in every recording. The base class then renames the states in order
    of first appearance and sets

    ``labels_``
        ``(T,)`` state per step;
    ``change_points_``
        sorted first indices of each new segment, strictly inside ``(0, T)``;
    ``segments_``
        ``[(start, stop, label), ...]``, half-open;
    ``n_recordings_``
        the number of recordings;
    ``n_states_``
        the number of distinct states over all recordings. A number of states the user
        asks for is an upper bound: states can vanish when all their segments are shorter
        than the minimum duration, and ``fit`` then warns.

    For a single recording the first three are one array / list; for a list of
    recordings each is a list with one entry per recording.
    """

    #: shortest recording a subclass accepts
    _min_length: int = 2
    #: learned attributes that ``_fit_labels`` sets as one list entry per recording; the
    #: base class unwraps them to the single entry when one recording was given
    _per_recording_attributes: tuple[str, ...] = ()
    #: the parameter, if any, through which a user asks for a number of states
    _requested_states: str | None = None

    @abstractmethod
    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        """Return one ``(T_i,)`` integer label array per recording (labels shared across recordings)."""

    def fit(self, X: Any, y: Any = None) -> "BaseSegmenter":
        """Segment one recording or a list of recordings.

        Parameters
        ----------
        X : array-like of shape (T,) or (T, D), or a list of them, or (N, T, D)
        y : ignored

        Returns
        -------
        self
        """
        recordings, single = check_recordings(X, "X", min_length=self._min_length)
        raw = self._fit_labels(recordings)
        sizes = [r.shape[0] for r in recordings]
        if len(raw) != len(recordings) or any(np.shape(lab) != (n,) for lab, n in zip(raw, sizes)):
            raise RuntimeError(f"{type(self).__name__}._fit_labels returned labels of the wrong shapes")
        joint = relabel_in_order_of_appearance(np.concatenate([np.asarray(lab) for lab in raw]))
        labels = np.split(joint, np.cumsum(sizes)[:-1])
        change_points = [labels_to_change_points(lab) for lab in labels]
        segments = [labels_to_segments(lab) for lab in labels]
        self.n_recordings_ = len(recordings)
        self.n_states_ = int(joint.max()) + 1
        requested = None if self._requested_states is None else getattr(self, self._requested_states)
        if requested is not None and self.n_states_ < requested:
            warnings.warn(
                f"{type(self).__name__}({self._requested_states}={requested}) found {self.n_states_} state(s): "
                "the others had no segment long enough to keep (the minimum duration, and for "
                "DeepSegmenter the change-point cost); n_states_ is the number in the result",
                UserWarning,
                stacklevel=2,
            )
        if single:
            self.labels_, self.change_points_, self.segments_ = labels[0], change_points[0], segments[0]
            for name in self._per_recording_attributes:
                setattr(self, name, getattr(self, name)[0])
        else:
            self.labels_, self.change_points_, self.segments_ = labels, change_points, segments
        return self

    def fit_predict(self, X: Any, y: Any = None) -> np.ndarray | list[np.ndarray]:
        """Fit and return ``labels_``."""
        return self.fit(X).labels_
