"""The one criterion that turns per-window states into change points: a minimum description length.

The clustering (eq. 2) gives every window a state; what it does not say is which of its state
switches are real. A phase is a *regime*: a stretch of windows whose states are draws from one
distribution over the states. That distribution may be one state throughout (a hold, a reach),
or several states that alternate faster than the phase changes (the sub-strokes of a repeated
gesture, the parts of a periodic pattern seen through a window shorter than the pattern).
Cutting each recording's state sequence into regimes has the description length

    DL = Σ_regimes KT(n_r / τ)  +  β · (number of regime boundaries),    β = log(n / τ),

where ``n_r`` are the counts of each state in the regime, ``KT`` is the Krichevsky–Trofimov code
length of a sequence with those counts (a universal code for an unknown distribution: it pays
for learning the distribution as it goes), ``τ`` is the number of windows that one independent
draw of a state is worth (overlapping windows share samples), and a boundary, at one of the
state switches, costs its position among the ``n / τ`` independent ones (two-part MDL, Rissanen
1978). A run of one state is a phase of its own exactly when coding it apart is shorter than
coding it among its neighbours; the only other constraint is a shortest phase of ``m`` windows
(the caller's minimum duration). The minimum is found exactly, by dynamic programming over
the state switches with PELT pruning (Killick et al. 2012): ``O(S² K)`` time at worst for ``S``
switches, near ``O(S K)`` when phases change along the recording, ``O(n K)`` memory.

Regimes are then named by *type*, so that a label means the same kind of phase in every
recording and in every part of one: regimes of one type share one distribution (one KT code for
their pooled counts), and each regime's type costs ``log T`` nats for ``T`` types. Types start
one per state (for the regimes of that one state) and one per other regime; the two whose
pooling lengthens the code least are merged while a merge shortens it, and while there are more
types than states. Neighbouring regimes that share a most frequent state therefore stay apart
where their distributions differ, and recurring phases get one name.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.special import gammaln

from .._validation import check_int, check_real
from ..exceptions import ValidationError

__all__ = ["regime_paths", "change_point_cost"]


def regime_paths(states: list[np.ndarray], tau: float, penalty: float = 1.0, min_length: int = 1) -> list[np.ndarray]:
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

    Returns
    -------
    list of ndarray of int, each (n_i,)
        The type of every window's regime, ``0 .. T-1`` with ``T <= K``; a type means the
        same in every recording.
    """
    tau = check_real(tau, "tau", minimum=0.0, strict=True)
    penalty = check_real(penalty, "penalty", minimum=0.0)
    min_length = check_int(min_length, "min_length", minimum=1)
    states = [np.asarray(s) for s in states]
    if not states or any(s.ndim != 1 or s.size == 0 or not np.issubdtype(s.dtype, np.integer) or s.min() < 0 for s in states):
        raise ValidationError("states must be non-empty 1-D arrays of integer states 0 .. K-1")
    states = [s.astype(np.intp) for s in states]
    n_states = int(max(s.max() for s in states)) + 1
    beta = change_point_cost(sum(s.size for s in states), tau, penalty)
    found = [_regime_bounds(s, n_states, tau, beta, min_length) for s in states]
    counts = np.concatenate([(cumulative[stops] - cumulative[starts]) / tau for starts, stops, cumulative in found])
    lengths = np.concatenate([stops - starts for starts, stops, _ in found])
    named = np.repeat(_regime_types(counts, n_states), lengths).astype(np.intp)
    return np.split(named, np.cumsum([s.size for s in states])[:-1])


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
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The regimes of least code length, as ``(starts, stops)``; also the cumulative symbol counts ``(n + 1, A)``.

    Each row emits ``symbols[i]``, a distribution over ``A`` symbols (default: its state, one-hot),
    and a regime costs ``code`` of its symbol counts over ``τ`` (default: their KT code); ``regret``
    bounds ``code(x) + code(y) − code(x + y)`` over the recording's counts (default: the KT code's).
    Regimes start at a state switch.
    """
    n = states.size
    m = min(min_length, n)
    symbols = np.eye(n_states)[states] if symbols is None else symbols
    cumulative = np.concatenate([np.zeros((1, symbols.shape[1])), np.cumsum(symbols, axis=0)])
    bounds = np.concatenate([[0], np.flatnonzero(states[1:] != states[:-1]) + 1, [n]])  # regimes start at a switch
    # best[j]: least code length of rows [0, bounds[j]) cut into regimes; first[j]: where its last regime starts
    best = np.full(bounds.size, np.inf)
    best[0] = -beta  # the first regime has no boundary to pay for
    first = np.zeros(bounds.size, dtype=np.intp)
    # KT(x + y) >= KT(x) + KT(y) - regret, the regret of the KT code being largest for counts all of
    # one state: a regime start that is already `regret` worse than the best can never be best later
    # (PELT pruning), so the search stays exact and near-linear in the switches. A start closer than
    # m rows is not yet allowed, and not pruned.
    if regret is None:
        regret = float(_kt_code_length(np.eye(1, symbols.shape[1])[0] * (n / tau)))
    candidates = np.zeros(1, dtype=np.intp)
    for j in range(1, bounds.size):
        allowed = bounds[j] - bounds[candidates] >= m
        if not np.any(allowed):
            continue
        fitted = np.full(candidates.size, np.inf)
        fitted[allowed] = best[candidates[allowed]] + code((cumulative[bounds[j]] - cumulative[bounds[candidates[allowed]]]) / tau)
        i = int(np.argmin(fitted))
        first[j], best[j] = candidates[i], fitted[i] + beta
        candidates = np.append(candidates[~allowed | (fitted - regret <= best[j])], j)
    stops, j = [], bounds.size - 1
    while j > 0:
        stops.append(j)
        j = first[j]
    stops = np.array(stops[::-1])
    return np.concatenate([[0], bounds[stops[:-1]]]), bounds[stops], cumulative


def _regime_types(counts: np.ndarray, max_types: int, code: Callable[[np.ndarray], np.ndarray] = _kt_code_length) -> np.ndarray:
    """A type for every regime (rows of ``counts``, its state counts over ``τ``), ``0 .. T-1`` with ``T <= max_types``.

    The code length of the types is ``Σ_types KT(pooled counts) + R log T`` for ``R`` regimes
    (``code`` in place of ``KT`` where given, e.g. over other symbols than the states).
    Regimes of one state start as that state's type (their distributions are the same); every
    other regime starts as a type of its own. The two types whose pooling lengthens the code
    least are then merged while that shortens it, or while ``T > max_types``.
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
    own = code(pooled)
    # extra code length of pooling two types (negative where they are alike), every pair
    cost = code(pooled[:, None, :] + pooled[None, :, :]) - own[:, None] - own[None, :]
    np.fill_diagonal(cost, np.inf)
    n_types = used.size
    while n_types > 1:
        a, b = np.unravel_index(int(np.argmin(cost)), cost.shape)
        if n_types <= max_types and cost[a, b] + n_regimes * (math.log(n_types - 1) - math.log(n_types)) >= 0.0:
            break
        pooled[a] += pooled[b]
        alive[b] = False
        owner[owner == b] = a
        own[a] = code(pooled[a])
        row = code(pooled[a][None, :] + pooled) - own[a] - own
        row[~alive] = np.inf
        row[a] = np.inf
        cost[a, :] = cost[:, a] = row
        cost[b, :] = cost[:, b] = np.inf
        n_types -= 1
    return np.unique(owner, return_inverse=True)[1]
