"""Stage 3 of :class:`~segpromp.segmentation.deep.DeepSegmenter`: the window rows clustered into states (eq. 2).

The rows (GRU states, raw descriptors, energy) are clustered by
:func:`~segpromp.segmentation.spectral.spectral_state_labels` on a kNN graph of at most
``_LANDMARKS`` windows; the number of states is where the relative eigengap of the normalised
Laplacian most exceeds the one of a drift without states (``_chain_corrected_eigengap``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["cluster_states", "state_count"]

_LANDMARKS = 800  # most windows the spectral graph is built on (evenly spaced in time)


def cluster_states(features: np.ndarray, n_states: int | None, random_state: int, **graph: Any) -> tuple[np.ndarray, dict[str, Any]]:
    """Stage 3's eq. (2) clustering of window features: ``n_states`` states, or ``_chain_corrected_eigengap``'s number when None.

    ``graph``: other settings of :func:`~segpromp.segmentation.spectral.spectral_state_labels`'s graph.
    """
    from ..spectral import spectral_state_labels

    # the eigengap may choose as many states as the graph can hold (max_states=None)
    cluster = dict(random_state=random_state, max_landmarks=_LANDMARKS, max_states=None, **graph)
    labels, info = spectral_state_labels(features, n_states=n_states, **cluster)
    if n_states is None:
        chosen = _chain_corrected_eigengap(info["eigenvalues"])
        if chosen != info["n_states"]:
            labels, info = spectral_state_labels(features, n_states=chosen, **cluster)
    return labels, info


def state_count(features: np.ndarray) -> int:
    """:func:`cluster_states`' number of states for ``features`` (``n_states=None``), from the spectrum alone."""
    from ..spectral import spectral_state_labels

    # one state asks for the eigenvalues without the k-means, which they do not depend on
    _, info = spectral_state_labels(features, n_states=1, max_landmarks=_LANDMARKS, max_states=None)
    return _chain_corrected_eigengap(info["eigenvalues"])


def _eigengap_scores(eigenvalues: np.ndarray, exponent: float = 2.0) -> np.ndarray:
    """``(λ_{K+1} / λ_K) ((K − 1) / K)^a`` for ``K = 2, 3, ...``: ``a = 2`` each relative gap over a chain's,
    ``a = 0`` the plain relative gap (eigenvalues floored at 1e-3: a graph of one state has ``λ_2 ≈ 0``)."""
    lam = np.maximum(np.asarray(eigenvalues, dtype=np.float64), 1e-3)
    k = np.arange(2, lam.size, dtype=np.float64)
    return lam[2:] / lam[1:-1] * ((k - 1.0) / k) ** exponent


def _chain_corrected_eigengap(eigenvalues: np.ndarray) -> int:
    """Number of states ``K >= 2`` whose relative eigengap most exceeds the one of a drift (1 when fewer than 3 eigenvalues).

    A recording that drifts without ever returning to a state gives a graph that is a chain
    (consecutive windows are each other's neighbours), whose normalised Laplacian has
    eigenvalues growing as ``(k − 1)²``: ``λ_{K+1} / λ_K = (K / (K − 1))²``, 4 at two states,
    with no state in the data. The plain relative gap ``argmax_K λ_{K+1} / λ_K`` therefore
    leans to two states; measured against the chain's, the gap is
    ``(λ_{K+1} / λ_K) ((K − 1) / K)²`` (``_eigengap_scores``), and ``K`` is where it is largest.
    """
    scores = _eigengap_scores(eigenvalues)
    return int(np.argmax(scores)) + 2 if scores.size else 1
