"""A library of movement primitives learned from unlabeled recordings.

segment → group the segments by state → one ProMP per state from all its segment
instances (each time-normalised to phase) → rebuild the recordings from the primitives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, clone

from ._validation import check_fitted, check_int, check_real, check_recordings, phase_grid
from .basis import GaussianBasis
from .exceptions import ValidationError
from .promp import ProMP
from .segmentation.base import BaseSegmenter, labels_to_change_points, labels_to_segments, merge_short_segments

__all__ = ["PrimitiveLibrary", "SegmentInstance", "bic_n_basis"]


@dataclass(frozen=True)
class SegmentInstance:
    """One occurrence of a state: recording index, half-open ``[start, stop)``, state label, weights ``(D*K,)``."""

    recording: int
    start: int
    stop: int
    state: int
    weights: np.ndarray


def _segment_rss(y: np.ndarray, n_basis: int, reg: float) -> float:
    """Residual sum of squares of a ridge least-squares fit of ``y`` ``(T, D)`` with ``n_basis`` bases."""
    phi = GaussianBasis(n_basis)(phase_grid(y.shape[0]))
    gram = phi.T @ phi
    gram[np.diag_indices_from(gram)] += reg * np.trace(gram) / n_basis
    weights = np.linalg.solve(gram, phi.T @ y)
    return float(np.sum((y - phi @ weights) ** 2))


def bic_n_basis(segments: list[np.ndarray], max_basis: int, reg: float) -> int:
    """Bases per dimension for instances ``(T_i, D)`` of one movement, by the Bayesian information criterion.

    ``BIC(K) = n log(RSS_K / n) + N D K log n`` over ``K = 1 .. min(max_basis, median T_i / 2)``,
    with ``n`` values and ``N`` instances: it stops adding bases once they only fit noise.
    """
    n_values = sum(seg.size for seg in segments)
    n_dims = segments[0].shape[1]
    limit = max(1, min(max_basis, int(np.median([len(s) for s in segments])) // 2))
    best, best_bic = 1, np.inf
    for k in range(1, limit + 1):
        rss = sum(_segment_rss(seg, k, reg) for seg in segments)
        bic = n_values * np.log(max(rss, 1e-300) / n_values) + len(segments) * n_dims * k * np.log(n_values)
        if bic < best_bic:
            best, best_bic = k, bic
    return best


class PrimitiveLibrary(BaseEstimator):
    """Segment recordings and learn one ProMP per recurring state.

    Parameters
    ----------
    segmenter : BaseSegmenter, optional
        Any segpromp segmenter (cloned before fitting). Default:
        ``SpectralSegmenter(random_state=random_state)``.
    n_basis : int, optional
        Bases per dimension of every primitive. Default: chosen per state by the Bayesian
        information criterion over all the state's instances,
        ``BIC(K) = n log(RSS_K / n) + N_s D K log n`` (``n`` values, ``N_s`` instances),
        which stops adding bases once they only fit noise.
    max_basis : int
        Largest number of bases the BIC search considers.
    refine : bool
        Move each segment boundary, within ``refine_radius`` samples, to where the two
        adjacent segments' least-squares fits have the smallest total residual (one sweep,
        keeping every segment at least ``2`` samples long).
    refine_radius : int, optional
        Search radius in samples (default: 2 % of the recording length, at least 2).
    reg : float
        Ridge regularisation of each fit (see :class:`~segpromp.promp.ProMP`).
    random_state : None, int or RandomState
        Seed handed to the default segmenter.

    Attributes
    ----------
    segmenter_ : segmenter
        The fitted segmenter.
    primitives_ : dict of int to ProMP
        One ProMP per state.
    n_basis_ : dict of int to int
        Bases per dimension of each state's primitive.
    instances_ : list of SegmentInstance
        Every segment occurrence with its own weights.
    change_points_, labels_, segments_
        The (refined) segmentation, as for segmenters: one entry per recording for a list.
    """

    def __init__(
        self,
        segmenter: Any = None,
        n_basis: int | None = None,
        max_basis: int = 30,
        refine: bool = True,
        refine_radius: int | None = None,
        reg: float = 1e-6,
        random_state: Any = None,
    ) -> None:
        self.segmenter = segmenter
        self.n_basis = n_basis
        self.max_basis = max_basis
        self.refine = refine
        self.refine_radius = refine_radius
        self.reg = reg
        self.random_state = random_state

    def fit(self, X: Any, y: Any = None) -> "PrimitiveLibrary":
        """Segment ``X`` (one recording or a list) and learn the primitives; returns self."""
        recordings, single = check_recordings(X, "X")
        shortest = min(r.shape[0] for r in recordings)
        max_basis = check_int(self.max_basis, "max_basis", minimum=1)
        if self.n_basis is not None:
            check_int(self.n_basis, "n_basis", minimum=1, maximum=shortest)
        check_real(self.reg, "reg", minimum=0.0)
        if not isinstance(self.refine, (bool, np.bool_)):
            raise ValidationError(f"refine must be True or False, got {self.refine!r}")
        if self.refine_radius is not None:
            check_int(self.refine_radius, "refine_radius", minimum=0)
        if self.segmenter is None:
            from .segmentation.spectral import SpectralSegmenter

            segmenter = SpectralSegmenter(random_state=self.random_state)
        elif isinstance(self.segmenter, BaseSegmenter):
            segmenter = clone(self.segmenter)
        else:
            raise ValidationError(f"segmenter must be a segpromp segmenter, got {type(self.segmenter).__name__}")
        segmenter.fit(recordings[0] if single else recordings)
        # a primitive needs at least two samples per instance
        labels = [merge_short_segments(lab, 2) for lab in ([segmenter.labels_] if single else segmenter.labels_)]

        pieces = [(r, start, stop, state) for r, lab in enumerate(labels) for start, stop, state in labels_to_segments(lab)]
        n_basis = self._choose_bases(recordings, pieces, max_basis)
        if self.refine:
            labels = [self._refine(recordings[r], lab, n_basis) for r, lab in enumerate(labels)]
            pieces = [(r, start, stop, state) for r, lab in enumerate(labels) for start, stop, state in labels_to_segments(lab)]

        primitives, instances = {}, []
        for state in sorted(n_basis):
            members = [p for p in pieces if p[3] == state]
            model = ProMP(n_basis=n_basis[state], reg=self.reg).fit([recordings[r][start:stop] for r, start, stop, _ in members])
            primitives[state] = model
            instances += [SegmentInstance(r, start, stop, state, w) for (r, start, stop, _), w in zip(members, model.weights_)]
        instances.sort(key=lambda inst: (inst.recording, inst.start))

        self.segmenter_ = segmenter
        self.primitives_ = primitives
        self.n_basis_ = n_basis
        self.instances_ = instances
        self.n_dims_ = recordings[0].shape[1]
        self._lengths = [r.shape[0] for r in recordings]
        self._single = single
        self._squeeze = single and np.ndim(X) == 1
        change_points = [labels_to_change_points(lab) for lab in labels]
        segments = [labels_to_segments(lab) for lab in labels]
        if single:
            self.labels_, self.change_points_, self.segments_ = labels[0], change_points[0], segments[0]
        else:
            self.labels_, self.change_points_, self.segments_ = labels, change_points, segments
        return self

    def _choose_bases(self, recordings: list[np.ndarray], pieces: list[tuple[int, int, int, int]], max_basis: int) -> dict[int, int]:
        states = sorted({p[3] for p in pieces})
        if self.n_basis is not None:
            return {state: int(self.n_basis) for state in states}
        return {
            state: bic_n_basis([recordings[r][start:stop] for r, start, stop, s in pieces if s == state], max_basis, self.reg)
            for state in states
        }

    def _refine(self, y: np.ndarray, labels: np.ndarray, n_basis: dict[int, int]) -> np.ndarray:
        """One sweep of boundary moves that lower the two neighbouring segments' fit residuals."""
        radius = self.refine_radius if self.refine_radius is not None else max(2, int(0.02 * len(y)))
        radius = check_int(radius, "refine_radius", minimum=0)
        segments = labels_to_segments(labels)
        bounds = [s[0] for s in segments] + [len(y)]
        states = [s[2] for s in segments]
        for i in range(1, len(segments)):
            lo, hi = max(bounds[i - 1] + 2, bounds[i] - radius), min(bounds[i + 1] - 2, bounds[i] + radius)
            if lo > hi:
                continue
            costs = [
                _segment_rss(y[bounds[i - 1] : c], n_basis[states[i - 1]], self.reg)
                + _segment_rss(y[c : bounds[i + 1]], n_basis[states[i]], self.reg)
                for c in range(lo, hi + 1)
            ]
            bounds[i] = lo + int(np.argmin(costs))
        return np.repeat(states, np.diff(bounds)).astype(np.intp)

    def reconstruct(self) -> Any:
        """The recording(s) rebuilt from each segment's primitive fit, in the shape given to ``fit``."""
        check_fitted(self, "primitives_")
        rebuilt = [np.empty((length, self.n_dims_)) for length in self._lengths]
        for inst in self.instances_:
            model = self.primitives_[inst.state]
            rebuilt[inst.recording][inst.start : inst.stop] = model.inverse_transform(inst.weights, phase_grid(inst.stop - inst.start))
        if self._single:
            return rebuilt[0][:, 0] if self._squeeze else rebuilt[0]
        return rebuilt
