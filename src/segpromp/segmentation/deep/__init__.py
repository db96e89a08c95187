"""Deep unsupervised segmentation: window autoencoder + RNN + spectral clustering (paper section II.A).

For one recording or several at once (needs ``segpromp[deep]``, i.e. torch), in four stages:

1. **Windows** (:mod:`segpromp.segmentation.features`). Every channel is z-scored over all
   recordings. The window ``w`` is the period at which the motion repeats
   (:func:`~segpromp.segmentation.features.fundamental_period`): the period of the strongest
   oscillation that stands out from red noise, times the multiple at which the autocorrelation
   repeats where that oscillation dominates (a pattern whose strongest harmonic is not its
   first); where there is none (or none longer than the shortest window, 8 steps), the steps
   over which the motion moves farther than its noise
   (:func:`~segpromp.segmentation.features.motion_scale`), at least 8; windows are centred every
   ``s = round(w / 5)`` steps.
2. **Networks** (:mod:`.networks`). The autoencoder with the manifold term of eq. (1) embeds
   every window; the bidirectional GRU reads the embeddings, and its hidden states
   ``[h→_t, h←_t]`` summarise the motion before and after each window.
3. **States** (eq. 2, :mod:`.states`, with :func:`~segpromp.segmentation.spectral.spectral_state_labels`). The
   hidden states (averaged over one window) joined with raw descriptors at the same centres
   (phase-invariant amplitude, local slope and spread over ``2 w0`` steps, ``w0`` the
   stride or, where it is longer, the motion's scale; the amplitudes as ``log(a + ν)``
   above each channel's noise ``ν``; not the local level: a movement primitive is the same
   wherever it is performed, and the windows still hold where), each block scaled to a total
   variance of 1, and with the
   same two amplitudes over all channels together
   (:func:`~segpromp.segmentation.features.log_energy`: how much the whole body moves, whatever
   the direction) and how fast it moves over one window, four and sixteen
   (:func:`~segpromp.segmentation.features.log_speeds`, edge-preserving: a reach slower than a window
   is a hold over one window), each speed weighted by its
   :func:`~segpromp.segmentation.features.reliability`, a block in the log's own units, are clustered
   on a Gaussian-affinity kNN graph; the number of states is where the relative eigengap of the
   normalised Laplacian most exceeds the one of a drift without states,
   ``argmax_K (λ_{K+1} / λ_K) ((K − 1) / K)²``, over every ``K`` that the graph can hold
   (``m // (k + 1)`` for ``m`` landmarks of ``k`` neighbours). All recordings are clustered together, so a
   state means the same in each, each one's rows centred on their own mean (what sets a demonstration
   apart as a whole, its offset or gain, is not a state); their number is the median of what this
   eigengap finds on each recording's own rows (on the rows of all, what only tells the recordings
   apart would count).
4. **Boundaries** (:mod:`segpromp.segmentation.boundaries`). One criterion decides which
   state switches are change points: the cut of each recording's window states into phases
   of minimum description length. A phase is a distribution over the states, one state
   throughout or several that alternate faster than the phase changes (a texture), coded
   with the Krichevsky–Trofimov estimator at one draw per half window (with
   ``nearest_windows``, also each window's nearest window in the clustered rows, inside its
   phase or not, which tells apart phases that pass through the same states in the same
   shares); a change point costs its position, ``log(n / τ)`` nats; every phase is at least
   ``min_duration`` long (default one window). Phases are named by type, a distribution
   shared by the phases that recur, so a label means the same in every recording.

Every length comes from the signal (its period), none from the recording's length. Memory is
``O(T·k)``: no ``T x T`` matrix is built anywhere.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Callable

import numpy as np

from ..._validation import check_int, check_random_state, check_real
from ...exceptions import ValidationError
from ..base import BaseSegmenter
from ..boundaries import change_point_cost, nearest_rows, regime_paths
from ..features import (
    MIN_WINDOW,
    Windows,
    fundamental_period,
    local_descriptors,
    log_energy,
    log_speeds,
    motion_scale,
    reliability,
    speed_lengths,
    standardised_block,
)
from . import networks
from .networks import Training, manifold_penalty, torch_module
from .states import cluster_states, state_count

__all__ = ["DeepSegmenter", "manifold_penalty"]

def _boolean(value: Any, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValidationError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _optional(check: Callable[..., Any], **limits: Any) -> Callable[[Any, str], Any]:
    return lambda value, name: None if value is None else check(value, name, **limits)


def _device_name(value: Any, name: str) -> str:
    if not isinstance(value, str):
        raise ValidationError(f"{name} must be a torch device name such as 'cpu' or 'cuda', got {value!r}")
    return value


#: every hyperparameter and how it is checked
_PARAMETERS: dict[str, Callable[[Any, str], Any]] = {
    "n_states": _optional(check_int, minimum=1),
    "window": _optional(check_int, minimum=2),
    "min_duration": _optional(check_int, minimum=1),
    "penalty": lambda v, n: check_real(v, n, minimum=0.0),
    "latent_dim": lambda v, n: check_int(v, n, minimum=1, maximum=1024),
    "hidden_dim": lambda v, n: check_int(v, n, minimum=1, maximum=1024),
    "nearest_windows": _boolean,
    "manifold_weight": lambda v, n: check_real(v, n, minimum=0.0),
    "epochs": lambda v, n: check_int(v, n, minimum=1, maximum=10_000),
    "device": _device_name,
    "verbose": _boolean,
}


class DeepSegmenter(BaseSegmenter):
    """Autoencoder + RNN + spectral clustering segmentation (paper section II.A, eqs. 1 and 2).

    See the module docstring for the four stages. Needs torch (``segpromp[deep]``):
    constructing the estimator without it raises an ImportError naming the extra.

    Parameters
    ----------
    n_states : int, optional
        Number of states to cluster into (an upper bound on ``n_states_``, see
        :class:`~segpromp.segmentation.base.BaseSegmenter`); chosen when None where the eigengap most
        exceeds the one of a drift without states, ``argmax_K (λ_{K+1} / λ_K) ((K − 1) / K)²``, up to
        as many states as the kNN graph can hold, and for several recordings the median of the
        numbers it finds on each recording's own windows.
    window : int, optional
        Window length in steps; when None the period at which the motion repeats,
        :func:`~segpromp.segmentation.features.fundamental_period`, or without one the steps over
        which the motion moves farther than its noise,
        :func:`~segpromp.segmentation.features.motion_scale` (at least 8; see the segmentation guide).
    min_duration : int, optional
        Shortest phase in steps; one window when None.
    penalty : float
        Multiplies the code length ``β = log(n / τ)`` of a change point: 1 is the minimum
        description length; above 1 fewer change points, below 1 more (0: change points
        cost nothing, and a phase ends wherever coding its states apart is shorter).
    nearest_windows : bool
        Also code each window's nearest window in the clustered rows (among those that share no
        sample with it) in the boundary criterion, inside its phase or not: ClaSP's signal, which
        tells apart phases whose windows pass through the same states in the same shares (a
        recording of repeated patterns, one shape per segment), one draw per window (the
        neighbours of overlapping windows are one match). Off by default: over ``random_state``
        0-2 it raises TSSB from 0.687 to 0.741, synthetic_task from 0.930 to 0.931 and reach_hold
        from 0.687 to 0.688, but lowers the paper's trajectories from 0.709 to 0.705, grating from
        0.902 to 0.888 and BasicMotions from 0.888 to 0.886 (synthetic_wide 0.853 either way); left
        out one suite at a time it is chosen on six folds, but its held-out sum is 5.637 against
        5.656 off: its gain is TSSB's (``benchmarks/segmentation_boundaries.py --seeds 0 1 2
        --variants current nearest_windows --grating-joint``, which also shows that the 12 grating
        demos fitted at once get the same phases with it). The search is then
        quadratic in the state switches.
    latent_dim : int
        Size of the autoencoder's embedding ``f(x)``.
    hidden_dim : int
        Size of each direction of the GRU's hidden state.
    manifold_weight : float
        ``λ`` of eq. (1).
    epochs : int
        Passes over the training windows (autoencoder) and, as many, over the training
        sub-sequences (RNN).
    device : str
        Torch device for training and inference, e.g. ``"cpu"`` or ``"cuda"`` (falls back
        to the CPU with a warning when CUDA is not available).
    verbose : bool
        Show the training's progress on stderr: a live bar on a terminal, otherwise (a log)
        one plain line per tenth of the epochs; nothing when False.
    random_state : None, int or RandomState
        Seeds the subsampling, the networks' initialisation and the clustering; torch's
        global random state is left as it was.

    Attributes
    ----------
    labels_, change_points_, segments_, n_states_, n_recordings_
        The common segmenter contract (see :class:`~segpromp.segmentation.base.BaseSegmenter`).
    window_ : int
        Window length used.
    stride_ : int
        Step between window centres.
    min_duration_ : int
        Shortest phase used, in steps.
    penalty_ : float
        The code length of one change point used, in nats (``penalty`` times ``β``).
    autocorrelation_time_ : float
        ``τ``, the windows that one independent draw of a state is worth (half a window).
    embedding_ : ndarray or list of ndarray
        ``(n_windows, latent_dim)`` autoencoder embeddings, one row per window centre
        (every ``stride_`` steps), per recording.
    hidden_states_ : ndarray or list of ndarray
        ``(n_windows, 2·hidden_dim)`` GRU states ``[h→_t, h←_t]`` at the same centres.
    window_states_ : ndarray or list of ndarray
        The clustering's state of every window, before the boundary criterion (its
        labels are states; ``labels_`` are phase types).
    spectral_info_ : dict
        What the spectral clustering returned besides the labels (eigenvalues, ...); for several
        recordings and ``n_states=None`` also ``"recording_n_states"``, the eigengap's number on
        each recording's own windows.
    loss_history_ : dict
        Per-epoch training losses: ``"reconstruction"``, ``"manifold"`` and ``"rnn"``.
    """

    _per_recording_attributes = ("embedding_", "hidden_states_", "window_states_")
    _min_length = 2 * MIN_WINDOW
    _requested_states = "n_states"

    def __init__(
        self,
        n_states: int | None = None,
        window: int | None = None,
        min_duration: int | None = None,
        penalty: float = 1.0,
        nearest_windows: bool = False,
        latent_dim: int = 8,
        hidden_dim: int = 32,
        manifold_weight: float = 1.0,
        epochs: int = 20,
        device: str = "cpu",
        verbose: bool = True,
        random_state: Any = None,
    ) -> None:
        torch_module()  # fail at construction, naming the extra, when torch is missing
        self.n_states = n_states
        self.window = window
        self.min_duration = min_duration
        self.penalty = penalty
        self.nearest_windows = nearest_windows
        self.latent_dim = latent_dim
        self.hidden_dim = hidden_dim
        self.manifold_weight = manifold_weight
        self.epochs = epochs
        self.device = device
        self.verbose = verbose
        self.random_state = random_state

    def _check_params(self, t_min: int) -> dict[str, Any]:
        p = {name: check(getattr(self, name), name) for name, check in _PARAMETERS.items()}
        if p["window"] is not None and p["window"] > t_min // 2:
            raise ValidationError(f"window must be at most half the shortest recording ({t_min // 2} steps), got {p['window']}")
        return p

    def _resolve_device(self, name: str) -> Any:
        torch = torch_module()
        try:
            device = torch.device(name)
        except (RuntimeError, TypeError) as exc:
            raise ValidationError(f"device must be a torch device name such as 'cpu' or 'cuda', got {name!r}") from exc
        if device.type == "cuda" and not torch.cuda.is_available():
            warnings.warn("device='cuda' was requested but CUDA is not available; using the CPU", RuntimeWarning, stacklevel=4)
            device = torch.device("cpu")
        return device

    # ------------------------------------------------------------------ fit
    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        p = self._check_params(min(r.shape[0] for r in recordings))
        device = self._resolve_device(p["device"])
        rng = check_random_state(self.random_state)
        scaled = _z_scored(recordings)
        if all(np.ptp(x, axis=0).max() == 0.0 for x in scaled):  # no variation: one phase
            return self._constant(recordings)
        windows = self._windows(scaled, p)
        hidden = self._learn(windows, p, device, rng)
        states, features = self._states(scaled, hidden, p, rng)
        return self._boundaries(states, features, [r.shape[0] for r in recordings], p)

    def _constant(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        """A recording without variation is one phase; nothing is learned from it."""
        self.window_, self.stride_, self.min_duration_ = MIN_WINDOW, 1, MIN_WINDOW
        self.penalty_, self.autocorrelation_time_ = 0.0, 1.0
        self.embedding_ = self.hidden_states_ = [np.zeros((r.shape[0], 0)) for r in recordings]
        self.window_states_ = [np.zeros(r.shape[0], dtype=np.intp) for r in recordings]
        self.spectral_info_, self.loss_history_ = {}, {"reconstruction": [], "manifold": [], "rnn": []}
        return [np.zeros(r.shape[0], dtype=np.intp) for r in recordings]

    def _windows(self, scaled: list[np.ndarray], p: dict[str, Any]) -> list[Windows]:
        """Stage 1: the window from the signal's period, the stride, the windows."""
        window = default_window(scaled) if p["window"] is None else p["window"]
        self.window_, self.stride_ = window, max(1, int(round(window / 5)))
        self.min_duration_ = window if p["min_duration"] is None else p["min_duration"]
        return [Windows(x, window, self.stride_) for x in scaled]

    def _learn(self, windows: list[Windows], p: dict[str, Any], device: Any, rng: np.random.RandomState) -> list[np.ndarray]:
        """Stage 2: autoencoder (eq. 1) embeddings, then the GRU's hidden states."""
        torch = torch_module()
        settings = Training(p["latent_dim"], p["hidden_dim"], p["manifold_weight"], p["epochs"], p["verbose"])
        horizon = self._horizon()
        previous_det, previous_threads = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.set_num_threads(1)  # the networks are small: one thread is fastest and reproducible
        try:
            with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
                torch.manual_seed(int(rng.randint(0, 2**31 - 1)))
                encoder, history = networks.train_autoencoder(windows, settings, device, rng)
                embeddings = [networks.embed(encoder, w, device) for w in windows]
                stacked = np.concatenate(embeddings)
                mean, std = stacked.mean(axis=0), stacked.std(axis=0) + 1e-8
                embeddings = [(e - mean) / std for e in embeddings]
                rnn, history["rnn"] = networks.train_rnn(embeddings, horizon, settings, device, rng)
                hidden = [networks.hidden_states(rnn, e, horizon, device) for e in embeddings]
        finally:
            torch.use_deterministic_algorithms(previous_det)
            torch.set_num_threads(previous_threads)
        self.loss_history_ = history
        self.embedding_, self.hidden_states_ = embeddings, hidden
        return hidden

    def _horizon(self) -> int:
        """Window centres per window length: how far apart two windows stop overlapping."""
        return max(1, math.ceil(self.window_ / self.stride_))

    def _states(
        self, scaled: list[np.ndarray], hidden: list[np.ndarray], p: dict[str, Any], rng: np.random.RandomState
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Stage 3: eq. (2) clustering of hidden states + raw descriptors; the state of every window and the rows clustered, per recording."""
        splits = np.cumsum([h.shape[0] for h in hidden])[:-1]
        features = self._centred(self._state_features(scaled, hidden), splits)
        seed = int(rng.randint(0, 2**31 - 1))
        n_states, counts = p["n_states"], None
        if n_states is None and len(hidden) > 1:
            # the eigengap on each recording's own rows: on the rows of all, what only tells the
            # recordings apart (a session's offset) would count as states
            counts = [state_count(rows) for rows in np.split(features, splits)]
            n_states = self._joint_state_count(counts)
        labels, info = cluster_states(features, n_states, seed)
        self.spectral_info_ = info if counts is None else dict(info, recording_n_states=counts)
        self.window_states_ = np.split(labels, splits)
        return self.window_states_, np.split(features, splits)

    @staticmethod
    def _centred(features: np.ndarray, splits: np.ndarray) -> np.ndarray:
        """Each recording's rows less their own mean (a no-op for one recording, whose blocks are centred).

        Recordings fitted together are demonstrations of one task: what sets one apart as a whole, its
        offset in position or its gain, is not a state. Without it, the 12 grating demonstrations fitted
        at once can give their common grating phase two names, one per recording session
        (``benchmarks/segmentation_boundaries.py --grating-joint``, rows ``not_centred``).
        """
        return np.concatenate([rows - rows.mean(axis=0) for rows in np.split(features, splits)])

    @staticmethod
    def _joint_state_count(counts: list[int]) -> int:
        """The number of states of recordings fitted together, from each one's own: their median, rounded up.

        Each recording's own number estimates the task's; the median is the estimate that no single
        recording decides. With the most, one demonstration whose eigengap reads many states in its
        own variations splits every demonstration's phases into states of their own.
        """
        return int(math.ceil(np.median(counts)))

    def _state_features(self, scaled: list[np.ndarray], hidden: list[np.ndarray]) -> np.ndarray:
        """The rows eq. (2) clusters, one per window of every recording: the GRU states, the raw descriptors, their energy."""
        from scipy.ndimage import uniform_filter1d

        # averaged over one window: removes the within-period oscillation of the states
        learned = standardised_block(np.concatenate([uniform_filter1d(h, size=self._horizon(), axis=0, mode="nearest") for h in hidden]))
        w0 = descriptor_scale(scaled, self.stride_)
        scales = dict(median_sizes=(4 * w0 + 1,), scales=(2 * w0,))
        # amplitudes on a log scale: chosen over the linear one by leave-one-suite-out on every fold. Without the
        # local level: a movement primitive is the same wherever it is performed (a reach whatever its goal), and
        # with the level a phase that drifts (a slow sweep, a reach) is cut into states by position; the windows
        # the GRU reads still hold where the motion is. Leaving it out was chosen by leave-one-suite-out on every
        # fold (benchmarks/segmentation_boundaries.py, variant with_level)
        descriptors = local_descriptors(scaled, w0, log_amplitudes=True, levels=False, **scales)
        raw = standardised_block(np.concatenate([r[:: self.stride_] for r in descriptors]))
        # the same amplitudes over all channels together, a block of its own in the log's units (centred,
        # not z-scored: an energy that only carries noise, as over holds, keeps its small spread instead of
        # weighing as a block); chosen over the two blocks alone by leave-one-suite-out on every fold
        # (benchmarks/segmentation_boundaries.py)
        energy = np.concatenate([e[:: self.stride_] for e in log_energy(scaled, w0, **scales)])
        # in the same block and units, how fast the motion moves over one window, four and sixteen (a reach
        # slower than a window is a hold over one window), read edge-preserving; each weighted by its
        # reliability, so that a speed which only carries noise weighs nothing (chosen by leave-one-suite-out
        # on every fold: benchmarks/segmentation_boundaries.py, variants without_speeds, speed_scales_*)
        speeds = [v[:: self.stride_] for v in log_speeds(scaled, self.window_)]
        lengths = speed_lengths(self.window_, min(x.shape[0] for x in scaled))
        weights = reliability(speeds, [max(1, round(n / self.stride_)) for n in lengths])
        block = np.concatenate([energy, np.concatenate(speeds) * weights], axis=1)
        block = (block - block.mean(axis=0)) / math.sqrt(energy.shape[1] + float(np.sum(weights**2)))
        return np.concatenate([learned, raw, block], axis=1)

    def _boundaries(self, states: list[np.ndarray], features: list[np.ndarray], sizes: list[int], p: dict[str, Any]) -> list[np.ndarray]:
        """Stage 4: each recording's window states and nearest windows cut into the phases of minimum description length, per step."""
        # one state draw per half window: chosen over one draw per shortest run and per 2 w / s
        # rows by leave-one-suite-out (benchmarks/segmentation_boundaries.py), h / 2 on every fold
        self.autocorrelation_time_ = 0.5 * self._horizon()
        self.penalty_ = change_point_cost(sum(lab.size for lab in states), self.autocorrelation_time_, p["penalty"])
        min_windows = max(1, math.ceil(self.min_duration_ / self.stride_))
        # windows closer than one window length share samples: trivial matches
        exclusion = self._horizon()
        neighbours = [nearest_rows(rows, exclusion) for rows in features] if p["nearest_windows"] else None
        paths = regime_paths(states, self.autocorrelation_time_, p["penalty"], min_windows, neighbours, exclusion)
        # each step takes the phase of its nearest window centre
        return [path[np.minimum((np.arange(n) + self.stride_ // 2) // self.stride_, path.size - 1)] for path, n in zip(paths, sizes)]


def default_window(scaled: list[np.ndarray]) -> int:
    """DeepSegmenter's window when none is given: the period at which the motion repeats
    (:func:`~segpromp.segmentation.features.fundamental_period`) or, without one that a window resolves, the
    steps over which the motion moves farther than its noise (:func:`~segpromp.segmentation.features.motion_scale`);
    at least ``MIN_WINDOW``, at most half the shortest recording."""
    period = fundamental_period(scaled)
    scale = period if period is not None and period >= MIN_WINDOW else motion_scale(scaled)
    window = MIN_WINDOW if scale is None else max(MIN_WINDOW, int(round(scale)))
    return min(window, min(x.shape[0] for x in scaled) // 2)


def descriptor_scale(scaled: list[np.ndarray], stride: int) -> int:
    """``w0`` of the raw descriptors (level and slope over ``w0`` steps, the rest over ``2 w0``): the stride
    between window centres (at least 2) or, where it is longer, :func:`~segpromp.segmentation.features.motion_scale`.

    Over fewer steps than the motion takes to leave its noise, the descriptors of a slow move are those of
    a hold; the window is that long where there is no period, and the stride a fifth of it.
    """
    return max(2, stride, motion_scale(scaled) or 0)


def _z_scored(recordings: list[np.ndarray]) -> list[np.ndarray]:
    """Every channel z-scored over all recordings; a constant channel becomes 0."""
    stacked = np.concatenate(recordings)
    mean, scale = stacked.mean(axis=0), stacked.std(axis=0)
    scale[scale <= 1e-12 * np.maximum(1.0, np.abs(mean))] = np.inf
    return [(r - mean) / scale for r in recordings]
