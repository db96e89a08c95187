"""Issue 14 experiments: the library's regime criterion (``segpromp.segmentation.boundaries``) with other codes.

``boundaries.regime_paths`` codes every phase as draws from one distribution over the window
states (a Krichevsky–Trofimov code of their counts). Here the library's own exact search and
naming by type (``_regime_bounds``, ``_regime_types``) run over other per-row *symbol distributions*:

* ``soft``: each row's kNN posterior over the states, the share of its ``k`` nearest landmarks
  of the clustering in each state, so that a window between two states counts half in each;
* ``markov``: each row's transition from the previous row's state, coded per previous state
  (one KT code per row of the transition matrix): a phase is a first-order Markov chain over
  the states rather than independent draws;
* ``subset``: the states themselves, each phase coded as which of the ``K`` states it uses (``log K``
  for their number ``m``, ``log C(K, m)`` for which) and a KT code over those ``m`` alone: the KT
  code over all ``K`` pays for every state in every phase, ``(K − 1) / 2 log n`` nats, however few
  of them a phase holds (a code for sparse distributions over a large alphabet; searched without
  pruning, as the subset code has no bound of the KT code's form).

And one code over other data than the states, :func:`neighbour_regime_path`: every row also emits
the time of its nearest row in feature space among those whose windows share no sample with its
own (``boundaries.nearest_rows``), coded with the states, positions uniform inside a phase (see there;
the library's ``nearest_windows`` codes them as exchangeable or local, whichever is shorter).

Change points stay at the clustering's state switches, every phase at least ``min_length`` rows;
a regime whose symbols are all one is named as that symbol's type to start with, as in the library.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.special import gammaln

from segpromp.segmentation import boundaries

Code = Callable[[np.ndarray], np.ndarray]


def kt_code(n_states: int, markov: bool) -> Code:
    """The code length of symbol counts ``(..., A)``: one KT code, or one per previous state (``A = K²``)."""
    if not markov:
        return boundaries._kt_code_length
    return lambda counts: boundaries._kt_code_length(counts.reshape(counts.shape[:-1] + (n_states, n_states))).sum(-1)


def subset_code(counts: np.ndarray) -> np.ndarray:
    """The ``subset`` code length (nats) of state counts ``(..., K)``: which states occur, then KT over those alone."""
    k = counts.shape[-1]
    used = counts > 0
    m = used.sum(-1)
    kt = gammaln(counts.sum(-1) + m / 2) - gammaln(np.maximum(m, 1) / 2) - np.where(used, gammaln(counts + 0.5) - gammaln(0.5), 0.0).sum(-1)
    which = math.log(k) + gammaln(k + 1) - gammaln(m + 1) - gammaln(k - m + 1)
    return np.where(m > 0, kt + which, 0.0)


def symbol_rows(states: np.ndarray, n_states: int, kind: str, soft: np.ndarray | None = None) -> np.ndarray:
    """``(n, A)`` per-row symbol distributions of ``kind`` (``soft``: the rows' posteriors, given)."""
    if kind == "soft":
        return soft
    if kind == "markov":
        previous = np.r_[states[0], states[:-1]]
        return np.eye(n_states * n_states)[previous * n_states + states]
    if kind == "subset":
        return np.eye(n_states)[states]
    raise ValueError(kind)


def regime_path(states: np.ndarray, tau: float, min_length: int, kind: str, soft: np.ndarray | None = None, penalty: float = 1.0) -> np.ndarray:
    """One recording's phases of least description length under the code of ``kind``, named by type."""
    states = np.asarray(states, dtype=np.intp)
    n_states = int(states.max()) + 1
    markov = kind == "markov"
    code = subset_code if kind == "subset" else kt_code(n_states, markov)
    rows = symbol_rows(states, n_states, kind, soft)
    beta = boundaries.change_point_cost(states.size, tau, penalty)
    # KT's regret is largest for counts all of one symbol; a Markov code pays it once per previous state
    regret = float(boundaries._kt_code_length(np.eye(1, n_states)[0] * (states.size / tau))) * (n_states if markov else 1)
    regret = math.inf if kind == "subset" else regret
    starts, stops, cumulative = boundaries._regime_bounds(states, n_states, tau, beta, min_length, rows, code, regret)
    types = boundaries._regime_types((cumulative[stops] - cumulative[starts]) / tau, n_states, code)
    return np.repeat(types, stops - starts)


class _ExchangeableCode(boundaries._NeighbourCode):
    """The library's neighbour code with its inside positions always uniform over the phase (no local code, no choice)."""

    def cost(self, starts: np.ndarray, j: int) -> np.ndarray:
        inside = np.cumsum(self.inside)[starts]
        size = (self.bounds[j] - self.bounds[starts]).astype(np.float64)
        outside = size - inside
        flags = boundaries._kt_code_length(np.stack([inside, outside], axis=-1) / self.tau)
        return flags + (inside * np.log(size) + outside * np.log(np.maximum(self.n - size, 1.0))) / self.tau


def neighbour_regime_path(states: np.ndarray, features: np.ndarray, tau: float, min_length: int, exclusion: int) -> np.ndarray:
    """One recording's phases of least description length of its states *and* its rows' nearest neighbours, each its own label.

    A phase ``[a, b)`` of ``L`` rows codes its states as the library does (KT of their counts over
    ``τ``), and each row's nearest row (``boundaries.nearest_rows``) as: inside the phase or not (a KT code
    of the two counts), then its position, uniform over the phase's ``L`` rows or over the other
    ``n − L`` (all one draw per ``exclusion`` rows, as the library's). Where a phase's rows resemble each other more than
    the rest, their neighbours fall inside and a boundary saves ``log(n / L)`` nats per row: the
    signal that ClaSP tests split by split, here in the same description length as the states.
    The library's exact search (``boundaries._regime_bounds``) with this code (``_ExchangeableCode``).
    """
    states = np.asarray(states, dtype=np.intp)
    n_states = int(states.max()) + 1
    nearest = boundaries.nearest_rows(features, exclusion)
    beta = boundaries.change_point_cost(states.size, tau)
    _, stops, _ = boundaries._regime_bounds(states, n_states, tau, beta, min_length, neighbours=nearest, exclusion=exclusion, neighbour_code=_ExchangeableCode)
    # every phase its own name: types of the states' counts would pool the phases that differ only in their neighbours
    return _own_names(stops)


def _own_names(stops: np.ndarray) -> np.ndarray:
    """Every row's phase number, each phase its own label (``stops``: where each phase ends)."""
    return np.repeat(np.arange(stops.size), np.diff(np.concatenate([[0], stops])))


def k_nearest_rows(features: np.ndarray, exclusion: int, k: int) -> np.ndarray | None:
    """Each row's ``k`` nearest rows (Euclidean, nearest first) among those at least ``exclusion`` rows away, ``(k, n)``; None with too few rows."""
    from sklearn.neighbors import NearestNeighbors

    n = features.shape[0]
    if n < 2 * exclusion + k:
        return None
    found = NearestNeighbors(n_neighbors=2 * exclusion + k).fit(features).kneighbors(features, return_distance=False)
    far = np.abs(found - np.arange(n)[:, None]) >= exclusion
    # the first k far ones of each row, in order of distance (every row has at least k)
    order = np.argsort(~far, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(found, order, axis=1).T.astype(np.intp)


def several_neighbours_path(states: np.ndarray, features: np.ndarray, tau: float, min_length: int, exclusion: int, k: int) -> np.ndarray:
    """One recording's phases of least description length of its states and its rows' ``k`` nearest rows, each phase its own label.

    Each of the ``k`` neighbour streams is the library's neighbour code (``boundaries._NeighbourCode``:
    inside the phase or not, then exchangeable or local) at a ``k``-th of its weight: the ``k`` neighbours
    of a row are one draw among them, as ClaSP's ``k``-NN vote is one label per row.
    """
    states = np.asarray(states, dtype=np.intp)
    n_states = int(states.max()) + 1
    streams = k_nearest_rows(features, exclusion, k)
    beta = boundaries.change_point_cost(states.size, tau)
    if streams is None:
        _, stops, _ = boundaries._regime_bounds(states, n_states, tau, beta, min_length)
        return _own_names(stops)

    class Several:
        def __init__(self, _: np.ndarray, bounds: np.ndarray, tau: float, exclusion: int) -> None:
            self.parts = [boundaries._NeighbourCode(v, bounds, k * max(tau, float(exclusion)), exclusion) for v in streams]

        def advance(self, j: int) -> None:
            for part in self.parts:
                part.advance(j)

        def cost(self, starts: np.ndarray, j: int) -> np.ndarray:
            return sum(part.cost(starts, j) for part in self.parts)

    _, stops, _ = boundaries._regime_bounds(states, n_states, tau, beta, min_length, neighbours=streams[0], exclusion=exclusion, neighbour_code=Several)  # type: ignore[arg-type]
    return _own_names(stops)


def recurring_neighbours_path(states: np.ndarray, neighbours: np.ndarray, tau: float, min_length: int, exclusion: int) -> np.ndarray:
    """One recording's phases of least description length of its states and its rows' nearest rows, each phase its own label,
    a neighbour outside the phase that shares its row's state coded among that state's windows outside the phase.

    The library's neighbour code (``boundaries._NeighbourCode``) codes a row's neighbour as inside its phase
    (exchangeable or local) or, outside, uniformly over the other ``n − L`` rows. A phase that recurs (two
    oscillations of one kind either side of a short reach) then has its windows nearest to the other
    occurrence's, which only a phase holding both, and the reach between them, codes as inside. Here an
    outside neighbour with its row's state is coded as such (a third flag), uniformly over the rows of
    that state outside the phase: a recurrence of the same kind costs little wherever it is, and what a
    boundary saves is still that the rows of a phase are nearest to each other. The rows' neighbours must
    come from another representation than the one the states were clustered on: there nearly every
    neighbour shares its row's state, a neighbour outside its phase costs little wherever the phase ends,
    and the code cuts far more (``segmentation_boundaries.py``, variant ``nearest_windows_recurring``).
    """
    states = np.asarray(states, dtype=np.intp)
    n_states = int(states.max()) + 1
    rows = np.arange(states.size)
    same = states == states[neighbours]
    one_hot = np.eye(n_states)[states]
    state_count = np.concatenate([np.zeros((1, n_states)), np.cumsum(one_hot, axis=0)])
    same_count = np.concatenate([np.zeros((1, n_states)), np.cumsum(one_hot * same[:, None], axis=0)])

    class Recurring(boundaries._NeighbourCode):
        def __init__(self, neighbours: np.ndarray, bounds: np.ndarray, tau: float, exclusion: int) -> None:
            super().__init__(neighbours, bounds, tau, exclusion)
            order = np.argsort(np.maximum(rows, neighbours), kind="stable")
            self.same_state = np.where(same, states, -1)[order]  # each pair's shared state, -1 where none
            self.inside_same = np.zeros((bounds.size + 1, n_states))  # difference arrays over the starts, per state
            self.added_same = 0

        def advance(self, j: int) -> None:
            end = int(np.searchsorted(self.high, self.bounds[j], side="left"))
            shared, below = self.same_state[self.added_same : end], self.starts_below[self.added_same : end]
            keep = shared >= 0
            np.add.at(self.inside_same, (below[keep], shared[keep]), -1.0)
            np.add.at(self.inside_same[0], shared[keep], 1.0)
            self.added_same = end
            super().advance(j)

        def cost(self, starts: np.ndarray, j: int) -> np.ndarray:
            a, b = self.bounds[starts], self.bounds[j]
            size = (b - a).astype(np.float64)
            inside = np.cumsum(self.inside)[starts]
            outside_same_by_state = same_count[b] - same_count[a] - np.cumsum(self.inside_same, axis=0)[starts]
            outside_same = outside_same_by_state.sum(axis=1)
            other = size - inside - outside_same
            exchangeable = inside * np.log(size)
            local = inside * (math.log(2.0) + np.log(self.harmonic[size.astype(np.intp)])) + np.cumsum(self.lags)[starts]
            recurring = (outside_same_by_state * np.log(np.maximum(state_count[-1] - (state_count[b] - state_count[a]), 1.0))).sum(axis=1)
            flags = boundaries._kt_code_length(np.stack([inside, outside_same, other], axis=-1) / self.tau)
            return flags + (np.minimum(exchangeable, local) + recurring + other * np.log(np.maximum(self.n - size, 1.0))) / self.tau + math.log(2.0)

    beta = boundaries.change_point_cost(states.size, tau)
    _, stops, _ = boundaries._regime_bounds(states, n_states, tau, beta, min_length, neighbours=neighbours, exclusion=exclusion, neighbour_code=Recurring)
    return _own_names(stops)
