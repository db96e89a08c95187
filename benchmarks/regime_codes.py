"""Issue 14 experiments: the library's regime criterion (``segpromp.segmentation.boundaries``) with other codes.

``boundaries.regime_paths`` codes every phase as draws from one distribution over the window
states (a Krichevsky–Trofimov code of their counts). Here the library's own exact search and
naming by type (``_regime_bounds``, ``_regime_types``) run over other per-row *symbol distributions*:

* ``soft``: each row's kNN posterior over the states, the share of its ``k`` nearest landmarks
  of the clustering in each state, so that a window between two states counts half in each;
* ``markov``: each row's transition from the previous row's state, coded per previous state
  (one KT code per row of the transition matrix): a phase is a first-order Markov chain over
  the states rather than independent draws.

And one code over other data than the states, :func:`neighbour_regime_path`: every row also emits
the time of its nearest row in feature space among those whose windows share no sample with its
own (``boundaries.nearest_rows``), coded with the states, positions uniform inside a phase (see there;
the library's ``nearest_windows`` codes them as exchangeable or local, whichever is shorter).

Change points stay at the clustering's state switches, every phase at least ``min_length`` rows;
a regime whose symbols are all one is named as that symbol's type to start with, as in the library.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from segpromp.segmentation import boundaries

Code = Callable[[np.ndarray], np.ndarray]


def kt_code(n_states: int, markov: bool) -> Code:
    """The code length of symbol counts ``(..., A)``: one KT code, or one per previous state (``A = K²``)."""
    if not markov:
        return boundaries._kt_code_length
    return lambda counts: boundaries._kt_code_length(counts.reshape(counts.shape[:-1] + (n_states, n_states))).sum(-1)


def symbol_rows(states: np.ndarray, n_states: int, kind: str, soft: np.ndarray | None = None) -> np.ndarray:
    """``(n, A)`` per-row symbol distributions of ``kind`` (``soft``: the rows' posteriors, given)."""
    if kind == "soft":
        return soft
    if kind == "markov":
        previous = np.r_[states[0], states[:-1]]
        return np.eye(n_states * n_states)[previous * n_states + states]
    raise ValueError(kind)


def regime_path(states: np.ndarray, tau: float, min_length: int, kind: str, soft: np.ndarray | None = None, penalty: float = 1.0) -> np.ndarray:
    """One recording's phases of least description length under the code of ``kind``, named by type."""
    states = np.asarray(states, dtype=np.intp)
    n_states = int(states.max()) + 1
    markov = kind == "markov"
    code = kt_code(n_states, markov)
    rows = symbol_rows(states, n_states, kind, soft)
    beta = boundaries.change_point_cost(states.size, tau, penalty)
    # KT's regret is largest for counts all of one symbol; a Markov code pays it once per previous state
    regret = float(boundaries._kt_code_length(np.eye(1, n_states)[0] * (states.size / tau))) * (n_states if markov else 1)
    starts, stops, cumulative = boundaries._regime_bounds(states, n_states, tau, beta, min_length, rows, code, regret)
    types = boundaries._regime_types((cumulative[stops] - cumulative[starts]) / tau, n_states, code)
    return np.repeat(types, stops - starts)


def neighbour_regime_path(states: np.ndarray, features: np.ndarray, tau: float, min_length: int, exclusion: int) -> np.ndarray:
    """One recording's phases of least description length of its states *and* its rows' nearest neighbours, each its own label.

    A phase ``[a, b)`` of ``L`` rows codes its states as the library does (KT of their counts over
    ``τ``), and each row's nearest row (``boundaries.nearest_rows``) as: inside the phase or not (a KT code
    of the two counts), then its position, uniform over the phase's ``L`` rows or over the other
    ``n − L`` (all over ``τ``, as the states). Where a phase's rows resemble each other more than
    the rest, their neighbours fall inside and a boundary saves ``log(n / L)`` nats per row: the
    signal that ClaSP tests split by split, here in the same description length as the states.
    The search is exact, over the state switches, without pruning (``O(S n)`` for ``S`` switches).
    """
    states = np.asarray(states, dtype=np.intp)
    n, n_states = states.size, int(states.max()) + 1
    nearest = boundaries.nearest_rows(features, exclusion)
    cumulative = np.concatenate([np.zeros((1, n_states)), np.cumsum(np.eye(n_states)[states], axis=0)])
    bounds = np.concatenate([[0], np.flatnonzero(states[1:] != states[:-1]) + 1, [n]])
    beta = boundaries.change_point_cost(n, tau)
    # a pair (row, its neighbour) is inside [a, b) iff a <= min and max < b: count pairs by min, added as b passes max
    low, high = np.minimum(np.arange(n), nearest), np.maximum(np.arange(n), nearest)
    order = np.argsort(high, kind="stable")
    by_low, added = np.zeros(n + 1), 0
    best = np.full(bounds.size, np.inf)
    best[0] = -beta
    first = np.zeros(bounds.size, dtype=np.intp)
    for j in range(1, bounds.size):
        b = bounds[j]
        while added < n and high[order[added]] < b:
            by_low[low[order[added]]] += 1
            added += 1
        allowed = np.flatnonzero(b - bounds[:j] >= min(min_length, n))
        if allowed.size == 0:
            continue
        a = bounds[allowed]
        size = (b - a).astype(float)
        inside = np.cumsum(by_low[::-1])[::-1][a]
        outside = size - inside
        neighbours = boundaries._kt_code_length(np.stack([inside, outside], axis=-1) / tau)
        neighbours += (inside * np.log(size) + outside * np.log(np.maximum(n - size, 1.0))) / tau
        fitted = best[allowed] + boundaries._kt_code_length((cumulative[b] - cumulative[a]) / tau) + neighbours
        i = int(np.argmin(fitted))
        best[j], first[j] = fitted[i] + beta, allowed[i]
    stops, j = [], bounds.size - 1
    while j > 0:
        stops.append(j)
        j = first[j]
    stops = bounds[np.array(stops[::-1])]
    # every phase its own name: types of the states' counts would pool the phases that differ only in their neighbours
    return np.repeat(np.arange(stops.size), np.diff(np.concatenate([[0], stops])))
