"""The one criterion that turns per-window states into change points: a minimum description length.

The clustering (eq. 2) gives every window a state; what it does not say is which of its state
switches are real. A phase is a *regime*: a stretch of windows whose states are draws from one
distribution over the states. That distribution may be one state throughout (a hold, a reach),
or several states that alternate faster than the phase changes (the sub-strokes of a repeated
gesture, the parts of a periodic pattern seen through a window shorter than the pattern).
Cutting each recording's state sequence into regimes has the description length

    DL = Σ_regimes [KT(n_r / τ) + N_r]  +  β · (number of regime boundaries),    β = log(n / τ),

where ``n_r`` are the counts of each state in the regime, ``KT`` is the Krichevsky–Trofimov code
length of a sequence with those counts (a universal code for an unknown distribution: it pays
for learning the distribution as it goes), ``τ`` is the number of windows that one independent
draw of a state is worth (overlapping windows share samples), and a boundary, at one of the
state switches, costs its position among the ``n / τ`` independent ones (two-part MDL, Rissanen
1978).

``N_r`` (optional: ``neighbours``; ``DeepSegmenter(nearest_windows=True)``) codes a second
stream, which the states cannot see: each window's *nearest window* in feature space among
those that share no sample with it (a matrix profile's nearest neighbour; the self-supervised
signal of ClaSP and FLOSS). Two phases whose windows pass through the same
states in the same shares (two kinds of heartbeat, two shapes traced the same way) are one
regime to the state code, but their windows are nearest to windows of their own phase. Each
window's neighbour is coded as inside its regime or not (a KT code of the two counts), then,
outside, uniformly over the other ``n − L`` windows; inside, by the shorter of two codes, chosen
per regime at one bit: *exchangeable*, uniformly over the regime's ``L`` windows (a stationary
phase, whose windows are alike wherever they are in it), or *local*, the neighbour's time lag by
a log-uniform code (a phase that drifts, whose windows are nearest to windows close in time).
A boundary thus saves ``log(n / L)`` per window where the windows of a phase resemble each other
more than the rest, and nothing where a phase only drifts: cutting a drift shortens no lag. All
of ``N_r`` is counted one draw per ``exclusion`` windows (at least ``τ``): the windows within one
exclusion zone share samples, and so do their neighbours, one match seen through overlapping windows.

A run of one state is a phase of its own exactly when coding it apart is shorter than coding it
among its neighbours; the only other constraint is a shortest phase of ``m`` windows (the
caller's minimum duration). The minimum is found exactly, by dynamic programming over the state
switches: ``O(S² K)`` time at worst for ``S`` switches and ``O(n K)`` memory, with PELT pruning
(Killick et al. 2012) for the states alone (near ``O(S K)`` when phases change along the
recording); the neighbours' code has no such bound, and is searched without pruning.

Regimes are then named by *type*, so that a label means the same kind of phase in every
recording and in every part of one: regimes of one type share one distribution (one KT code for
their pooled counts), and each regime's type costs ``log T`` nats for ``T`` types. Types start
one per state (for the regimes of that one state) and one per other regime; the two whose
pooling lengthens the code least are merged while a merge shortens it, and while there are
more types than states. Neighbouring regimes that share a most frequent state therefore stay
apart where their distributions differ, and recurring phases get one name. With neighbours, two
regimes that only their neighbours tell apart have alike state counts, which this code would
pool: the types of neighbouring regimes are then merged only while there are more types than
states.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.special import gammaln

from .._validation import check_int, check_real
from ..exceptions import ValidationError

__all__ = ["regime_paths", "change_point_cost", "nearest_rows"]


def regime_paths(
    states: list[np.ndarray],
    tau: float,
    penalty: float = 1.0,
    min_length: int = 1,
    neighbours: list[np.ndarray] | None = None,
    exclusion: int = 1,
) -> list[np.ndarray]:
    """The phases of least description length over each recording's window states, named by type.

    See the module docstring for the criterion.

    Parameters
    ----------
    states : list of ndarray of int, each (n_i,)
        The state of every window of each recording, ``0 .. K-1``, rows in time order.
    tau : float
        Windows that one independent draw of a state is worth (``> 0``).
    penalty : float
        Multiplies the code length of a regime boundary, ``β = log(n / τ)`` with ``n`` the
        windows of all recordings together (0: boundaries cost nothing, the regimes' own code
        lengths alone decide).
    min_length : int
        Shortest regime, in windows (a recording shorter than that is one regime).
    neighbours : list of (ndarray of int, each (n_i,), or None), optional
        Each window's nearest window in the same recording (:func:`nearest_rows`), coded with
        the states; None (for all, or for one recording): the states alone.
    exclusion : int
        The ``exclusion`` that ``neighbours`` were found with: no neighbour is closer in time.

    Returns
    -------
    list of ndarray of int, each (n_i,)
        The type of every window's regime, ``0 .. T-1`` with ``T <= K``; a type means the
        same in every recording.
    """
    tau = check_real(tau, "tau", minimum=0.0, strict=True)
    penalty = check_real(penalty, "penalty", minimum=0.0)
    min_length = check_int(min_length, "min_length", minimum=1)
    exclusion = check_int(exclusion, "exclusion", minimum=1)
    states = [np.asarray(s) for s in states]
    if not states or any(s.ndim != 1 or s.size == 0 or not np.issubdtype(s.dtype, np.integer) or s.min() < 0 for s in states):
        raise ValidationError("states must be non-empty 1-D arrays of integer states 0 .. K-1")
    states = [s.astype(np.intp) for s in states]
    if neighbours is None:
        neighbours = [None] * len(states)
    elif len(neighbours) != len(states) or any(v is not None and not _is_neighbour_array(v, s.size, exclusion) for v, s in zip(neighbours, states)):
        raise ValidationError(
            "neighbours must hold, for every window of each recording, the index of a window of the same recording at least exclusion windows away (or None)"
        )
    n_states = int(max(s.max() for s in states)) + 1
    beta = change_point_cost(sum(s.size for s in states), tau, penalty)
    found = [_regime_bounds(s, n_states, tau, beta, min_length, neighbours=v, exclusion=exclusion) for s, v in zip(states, neighbours)]
    counts = np.concatenate([(cumulative[stops] - cumulative[starts]) / tau for starts, stops, cumulative in found])
    lengths = np.concatenate([stops - starts for starts, stops, _ in found])
    apart = None
    if any(v is not None for v in neighbours):
        # regimes that only their neighbours tell apart have alike state counts, which the types would
        # pool: neighbouring regimes (within one recording, not across two) keep apart
        first_of_recording = np.cumsum([0] + [starts.size for starts, _, _ in found[:-1]])
        apart = np.setdiff1d(np.arange(1, counts.shape[0]), first_of_recording)
    named = np.repeat(_regime_types(counts, n_states, apart=apart), lengths).astype(np.intp)
    return np.split(named, np.cumsum([s.size for s in states])[:-1])


def _is_neighbour_array(v: np.ndarray, n: int, exclusion: int) -> bool:
    """Whether ``v`` gives each of ``n`` rows a row of the same recording, ``exclusion`` rows away or more."""
    v = np.asarray(v)
    return v.shape == (n,) and np.issubdtype(v.dtype, np.integer) and bool(np.all((v >= 0) & (v < n) & (np.abs(v - np.arange(n)) >= exclusion)))


def nearest_rows(features: np.ndarray, exclusion: int) -> np.ndarray | None:
    """Each row's nearest row (Euclidean) among those at least ``exclusion`` rows away in time.

    Rows closer than ``exclusion`` are trivial matches (windows that share samples). Found with
    scikit-learn's nearest neighbours, in chunks: no ``n x n`` matrix is built.

    Returns
    -------
    ndarray of int, shape (n,), or None
        None when some row has none (fewer than ``2 exclusion`` rows).
    """
    from sklearn.neighbors import NearestNeighbors

    exclusion = check_int(exclusion, "exclusion", minimum=1)
    features = np.asarray(features, dtype=np.float64)
    n = features.shape[0]
    if n <= 2 * exclusion - 1:
        return None
    # at most 2 exclusion - 1 rows (the row itself included) are within a row's exclusion zone, so
    # its 2 exclusion + 1 nearest hold one beyond it (all n rows do, when n >= 2 exclusion)
    found = NearestNeighbors(n_neighbors=min(n, 2 * exclusion + 1)).fit(features).kneighbors(features, return_distance=False)
    far = np.abs(found - np.arange(n)[:, None]) >= exclusion
    return found[np.arange(n), np.argmax(far, axis=1)].astype(np.intp)


def change_point_cost(n_windows: int, tau: float, penalty: float = 1.0) -> float:
    """``penalty · β``, ``β = log(n / τ)``: the code length of a change point, in nats (its position)."""
    return penalty * math.log(max(2.0, n_windows / tau))


def _kt_code_length(counts: np.ndarray) -> np.ndarray:
    """Krichevsky–Trofimov code length (nats) of symbol counts ``(..., K)``: ``−log`` of the Dirichlet(½) marginal."""
    k = counts.shape[-1]
    return gammaln(counts.sum(-1) + k / 2) - gammaln(k / 2) - (gammaln(counts + 0.5) - gammaln(0.5)).sum(-1)


def _regime_bounds(
    states: np.ndarray,
    n_states: int,
    tau: float,
    beta: float,
    min_length: int = 1,
    symbols: np.ndarray | None = None,
    code: Callable[[np.ndarray], np.ndarray] = _kt_code_length,
    regret: float | None = None,
    neighbours: np.ndarray | None = None,
    exclusion: int = 1,
    neighbour_code: type[_NeighbourCode] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regimes of least code length, as ``(starts, stops)``; also the cumulative symbol counts ``(n + 1, A)``.

    Each row emits ``symbols[i]``, a distribution over ``A`` symbols (default: its state, one-hot),
    and a regime costs ``code`` of its symbol counts over ``τ`` (default: their KT code); ``regret``
    bounds ``code(x) + code(y) − code(x + y)`` over the recording's counts (default: the KT code's).
    With ``neighbours`` (each row's nearest row, at least ``exclusion`` rows away), a regime also
    costs their code (:class:`_NeighbourCode`, or ``neighbour_code``, a subclass with another ``cost``).
    Regimes start at a state switch.
    """
    n = states.size
    m = min(min_length, n)
    symbols_given = symbols is not None
    symbols = np.eye(n_states)[states] if symbols is None else symbols
    cumulative = np.concatenate([np.zeros((1, symbols.shape[1])), np.cumsum(symbols, axis=0)])
    bounds = np.concatenate([[0], np.flatnonzero(states[1:] != states[:-1]) + 1, [n]])  # regimes start at a switch
    nearest = None if neighbours is None else (neighbour_code or _NeighbourCode)(neighbours, bounds, tau, exclusion)
    # best[j]: least code length of rows [0, bounds[j]) cut into regimes; first[j]: where its last regime starts
    best = np.full(bounds.size, np.inf)
    best[0] = -beta  # the first regime has no boundary to pay for
    first = np.zeros(bounds.size, dtype=np.intp)
    # KT(x + y) >= KT(x) + KT(y) - regret, the regret of the KT code being largest for counts all of
    # one state: a regime start that is already `regret` worse than the best can never be best later
    # (PELT pruning), so the search stays exact and near-linear in the switches. A start closer than
    # m rows is not yet allowed, and not pruned. The neighbours' code has no such bound: with it,
    # nothing is pruned.
    if regret is None:
        regret = float(_kt_code_length(np.eye(1, symbols.shape[1])[0] * (n / tau)))
    candidates = np.zeros(1, dtype=np.intp)
    # without pruning, the states' KT code of every candidate regime is kept up to date one run at a
    # time (a run adds one state's count), where the rows emit their state: O(1) per candidate and
    # run, not O(K) (with pruning the few candidates left cost little, and are recomputed exactly)
    incremental = nearest is not None and not symbols_given and code is _kt_code_length
    running = np.zeros(1)
    for j in range(1, bounds.size):
        if incremental:
            run, state = (bounds[j] - bounds[j - 1]) / tau, states[bounds[j - 1]]
            total = (bounds[j - 1] - bounds[candidates]) / tau
            own = (cumulative[bounds[j - 1], state] - cumulative[bounds[candidates], state]) / tau
            running += gammaln(total + run + n_states / 2) - gammaln(total + n_states / 2) - gammaln(own + run + 0.5) + gammaln(own + 0.5)
        if nearest is not None:
            nearest.advance(j)
        allowed = bounds[j] - bounds[candidates] >= m
        if not np.any(allowed):
            continue
        starts = candidates[allowed]
        fitted = np.full(candidates.size, np.inf)
        states_code = running[allowed] if incremental else code((cumulative[bounds[j]] - cumulative[bounds[starts]]) / tau)
        fitted[allowed] = best[starts] + states_code
        if nearest is not None:
            fitted[allowed] += nearest.cost(starts, j)
        i = int(np.argmin(fitted))
        first[j], best[j] = candidates[i], fitted[i] + beta
        kept = ~allowed | (fitted - regret <= best[j]) if nearest is None else np.ones(candidates.size, dtype=bool)
        candidates, running = np.append(candidates[kept], j), np.append(running[kept], 0.0)
    stops, j = [], bounds.size - 1
    while j > 0:
        stops.append(j)
        j = first[j]
    stops = np.array(stops[::-1])
    return np.concatenate([[0], bounds[stops[:-1]]]), bounds[stops], cumulative


class _NeighbourCode:
    """The code length of each row's nearest row, for regimes ``[bounds[i], bounds[j])`` (see the module docstring).

    A row and its neighbour are both inside a regime ``[a, b)`` when ``a <= min`` and ``max < b``;
    as ``j`` advances, the pairs whose ``max`` it passes are added, each to the starts ``a <=`` its
    ``min``, so every regime's count of inside neighbours and their lags' code is at hand.
    """

    def __init__(self, neighbours: np.ndarray, bounds: np.ndarray, tau: float, exclusion: int) -> None:
        rows = np.arange(neighbours.size)
        low, high = np.minimum(rows, neighbours), np.maximum(rows, neighbours)
        order = np.argsort(high, kind="stable")
        self.high = high[order]
        self.starts_below = np.searchsorted(bounds, low[order], side="right")  # the starts a pair is inside from
        lag = np.abs(neighbours - rows)[order] - exclusion + 1  # 1 .. : lags closer than the exclusion are not possible
        self.lag_code = np.log(np.maximum(lag, 1))
        # one draw per exclusion zone: the neighbours of rows whose windows overlap are one match, shifted
        self.bounds, self.tau, self.n = bounds, max(tau, float(exclusion)), neighbours.size
        self.inside = np.zeros(bounds.size + 1)  # difference arrays over the starts
        self.lags = np.zeros(bounds.size + 1)
        self.added = 0
        self.harmonic = np.concatenate([[1.0], np.cumsum(1.0 / np.arange(1, self.n + 1))])

    def advance(self, j: int) -> None:
        """Add the pairs that lie before ``bounds[j]``."""
        end = int(np.searchsorted(self.high, self.bounds[j], side="left"))
        new = slice(self.added, end)
        np.add.at(self.inside, self.starts_below[new], -1.0)
        np.add.at(self.lags, self.starts_below[new], -self.lag_code[new])
        self.inside[0] += end - self.added
        self.lags[0] += self.lag_code[new].sum()
        self.added = end

    def cost(self, starts: np.ndarray, j: int) -> np.ndarray:
        """Code length (nats) of the neighbours of the rows of regimes ``[bounds[starts], bounds[j])``."""
        inside = np.cumsum(self.inside)[starts]
        lags = np.cumsum(self.lags)[starts]
        size = (self.bounds[j] - self.bounds[starts]).astype(np.float64)
        outside = size - inside
        exchangeable = inside * np.log(size)  # uniform over the regime's rows
        local = inside * (math.log(2.0) + np.log(self.harmonic[size.astype(np.intp)])) + lags  # side, then log-uniform lag
        flags = _kt_code_length(np.stack([inside, outside], axis=-1) / self.tau)
        return flags + (np.minimum(exchangeable, local) + outside * np.log(np.maximum(self.n - size, 1.0))) / self.tau + math.log(2.0)


def _regime_types(
    counts: np.ndarray, max_types: int, code: Callable[[np.ndarray], np.ndarray] = _kt_code_length, apart: np.ndarray | None = None
) -> np.ndarray:
    """A type for every regime (rows of ``counts``, its state counts over ``τ``), ``0 .. T-1`` with ``T <= max_types``.

    The code length of the types is ``Σ_types KT(pooled counts) + R log T`` for ``R`` regimes
    (``code`` in place of ``KT`` where given, e.g. over other symbols than the states).
    Regimes of one state start as that state's type (their distributions are the same); every
    other regime starts as a type of its own. The two types whose pooling lengthens the code
    least are then merged while that shortens it, or while ``T > max_types``. Regime ``r`` of
    ``apart`` and regime ``r − 1`` are neighbours, whose boundary the search chose: their types
    are merged only while ``T > max_types``.
    """
    n_regimes = counts.shape[0]
    occupied = counts > 0
    pure = occupied.sum(axis=1) == 1
    # initial type of every regime: its state when it has one, else a type of its own after the states'
    start = np.where(pure, np.argmax(occupied, axis=1), counts.shape[1] + np.cumsum(~pure) - 1)
    used, owner = np.unique(start, return_inverse=True)
    pooled = np.zeros((used.size, counts.shape[1]))
    np.add.at(pooled, owner, counts)
    alive = np.ones(used.size, dtype=bool)
    # linked[a, b]: a regime of type a neighbours one of type b
    linked = np.zeros((used.size, used.size), dtype=bool)
    if apart is not None and len(apart):
        linked[owner[apart], owner[np.asarray(apart) - 1]] = True
        linked |= linked.T
    own = code(pooled)
    # extra code length of pooling two types (negative where they are alike), every pair
    cost = code(pooled[:, None, :] + pooled[None, :, :]) - own[:, None] - own[None, :]
    np.fill_diagonal(cost, np.inf)
    n_types = used.size
    while n_types > 1:
        free = np.where(linked, np.inf, cost)
        a, b = np.unravel_index(int(np.argmin(free)), cost.shape)
        if n_types > max_types and not np.isfinite(free[a, b]):  # too many types, and every pair neighbours
            a, b = np.unravel_index(int(np.argmin(cost)), cost.shape)
        elif n_types <= max_types and not free[a, b] + n_regimes * (math.log(n_types - 1) - math.log(n_types)) < 0.0:
            break
        pooled[a] += pooled[b]
        alive[b] = False
        owner[owner == b] = a
        linked[a] |= linked[b]
        linked[:, a] = linked[a]
        linked[a, a] = False
        own[a] = code(pooled[a])
        row = code(pooled[a][None, :] + pooled) - own[a] - own
        row[~alive] = np.inf
        row[a] = np.inf
        cost[a, :] = cost[:, a] = row
        cost[b, :] = cost[:, b] = np.inf
        n_types -= 1
    return np.unique(owner, return_inverse=True)[1]
