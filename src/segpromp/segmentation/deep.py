"""Deep unsupervised segmentation: window autoencoder + RNN + spectral clustering (paper section II.A).

The pipeline, for one recording or several at once (needs ``segpromp[deep]``, i.e. torch):

1. **Scaling and windows.** Every channel is z-scored over all recordings. The window
   length ``w`` is the dominant period of the signal (the highest peak of the summed
   per-channel power spectrum, at least two cycles per recording), clipped to
   ``[8, T_min / 20]``. Windows are centred every ``s = max(1, round(w / 5))`` steps;
   each is low-pass filtered (box of ``w / L`` samples) and resampled to ``L = min(w, 24)``
   points per channel, so the autoencoder's input size does not grow with ``w``. A window
   is described, per channel, by its mean level, its least-squares slope and the
   magnitude spectrum of what remains after removing that line: the description does
   not depend on where in its cycle a periodic motion is, so one periodic phase gives
   one compact cloud of windows. Each input feature is standardised over the training
   windows.
2. **Autoencoder with the manifold term** (eq. 1), ``L = L_recon + λ ‖∇_M f(x)‖²``,
   trained on at most ``max_train_windows`` randomly chosen windows. ``L_recon`` is the
   mean squared reconstruction error divided by the mean input variance. The manifold
   term is the graph-Laplacian smoothness of the encoder ``f`` on the
   ``n_neighbors``-nearest-neighbour graph of the training windows (Euclidean, on the
   standardised inputs), with self-tuning weights ``W_ij = exp(-‖x_i - x_j‖² / (σ_i σ_j))``,
   ``σ_i`` the distance of window ``i`` to its k-th neighbour; each mini-batch evaluates
   it on the edges of its windows: see :func:`manifold_penalty` for the exact formula.
3. **RNN.** A bidirectional GRU reads the sequence of (standardised) embeddings. Its
   self-supervised objective: the forward state ``h→_t`` predicts the embedding one
   window ahead, ``e_{t+k}``, and the backward state ``h←_t`` the embedding one window
   behind, ``e_{t-k}`` (``k = ceil(w / s)`` steps), by linear read-outs and mean squared
   error. So ``h_t = [h→_t, h←_t]`` summarises the motion before and after ``t``.
   The RNN is trained on random sub-sequences and run on overlapping chunks in one batch.
4. **Spectral clustering** of the hidden states (averaged over one window, which
   removes the within-period oscillation of periodic motion) joined with raw-signal
   descriptors at the same centres (the phase-invariant quadrature amplitude, its jump
   spikes removed by a running median, and the local level, slope and spread over ``2 s``
   steps, see :func:`_raw_features`): they keep apart adjacent phases that differ only
   in amplitude, which the learned states may blur. Each of the two blocks is z-scored
   per column and scaled to a total variance of 1, so both weigh the same whatever
   their sizes. They are clustered
   with the eq. (2) machinery of :func:`~segpromp.segmentation.spectral.spectral_state_labels`: Gaussian
   affinity on a sparse kNN graph of at most 800 states evenly spaced in time (the
   others take the state of their nearest one), σ by its heuristic (median kNN distance). Unless
   ``n_states`` is given, the number of states is the relative eigengap of the
   normalised Laplacian, ``K = argmax_{K >= 2} λ_{K+1} / λ_K`` (``λ_K`` floored at
   ``1e-3``): scale-free, and less prone than the absolute gap to splitting one slowly
   drifting phase into several states (it never chooses a single state: a recording
   with one phase relies on the minimum duration below). All recordings are clustered
   together, so labels agree across recordings. A phase at an end of a recording shorter
   than about two windows makes no cluster of its own (its few windows have most of their
   ``k`` neighbours elsewhere) and is out of the raw-window graph's reach below: its
   windows sit in a state they do not resemble. Where the windows that start or end a
   recording are, for at least ``min_duration`` steps, discords of their state (each
   one's nearest non-overlapping window of its state lies beyond the state's far-out
   fence, :func:`_end_phases_apart`), they become a state of their own (unless
   ``n_states`` is given).
5. **Change points** come from three complementary tests, per recording:

   * *jumps*, where the recording is piecewise smooth and noisy: the likelihood-ratio
     scan of :func:`~segpromp.segmentation.jumps.jump_scan` (one quadratic and one noise
     variance per channel against two, over ``r = max(8, w / 2)`` steps either side, and
     again with cubics over ``2 r``, which see weaker jumps far apart; at family-wise
     level ``jump_alpha``) is run first, and when it finds jumps and its model fits the
     recording
     (:attr:`~segpromp.segmentation.jumps.JumpScan.model_fits`: between the jumps found
     the quadratic leaves about the noise's variance and the statistic follows its null,
     and at most a quarter of the recording lies in segments shorter than
     ``min_duration``: the jumps are occasional) its jumps are
     change points and are not refined: the scan's maximum already places
     them, and no test of the state switches is as powerful there (the F-test of lines
     below is not made: on a curve it calls every split significant); the switches that
     the graph confirms are kept besides. A smooth motion whose curvature changes within
     ``w`` steps (the grating demonstrations, for one) or a periodic texture fails the
     check, and a smooth noisy motion without a jump (moves and holds) has none: the
     state switches are confirmed as below;
   * *state switches*: runs shorter than ``min_duration`` (default: ``w`` or 5 % of
     ``T_min``, whichever is larger) are merged into a neighbour, and a remaining switch
     is kept when the data confirm it: the raw signal's F-test of
     :func:`~segpromp.segmentation.spectral.prune_boundaries` (one line per channel
     against two, over ``2 w`` steps either side; a change of level or slope) at
     family-wise level ``alpha``, provided that two lines fit the signal there (their
     :func:`~segpromp.segmentation.spectral.two_line_misfit` over ``w`` steps either side
     is at most 4: within four times the noise variance; on a smooth motion that lines do
     not describe, every split is "significant"; with several recordings this check is
     not made: the switch is between states the joint clustering found recurring across
     them, and the graph, which sees one recording, would merge their short phases), or
     else by the raw-window graph statistic below of the stretch between the neighbouring
     switches split there, above ``cut_threshold`` (a change of shape, frequency or
     amplitude), by backward elimination: the weakest switch goes first and its
     neighbours are tested again on the longer stretch. The stretch reaches two windows
     either side; a phase shorter than that at an end of the recording is out of the
     graph's reach (its windows have no neighbours of their own), so the F-test alone
     decides there;
   * *regime changes*: the lag-conditional edge-count scan of
     :mod:`~segpromp.segmentation.cuts` on the k-nearest-neighbour graph of the scaled
     signal's windows of ``w`` steps (queries at the window centres, linked to windows
     at every step more than ``w`` steps away), searched top-down and kept above
     ``cut_threshold`` (:func:`~segpromp.segmentation.cuts.graph_cut_change_points`). It
     finds changes of shape that the state clustering merges. Where the clustering is
     clear that there is none (the window labels within ``min_duration`` either side of
     the change are all one state), the two disagree, and the change must also clear the
     Gaussian quantile at the F-test's Bonferroni level, ``z > Φ⁻¹(1 − alpha / T)``
     (about 4.5 for ``T`` = 3000); where the labels are mixed, the clustering has no
     opinion there and ``cut_threshold`` alone decides.

   The union (a regime change within ``w`` steps of a jump or a state switch is the same
   change) is labelled segment by segment: each takes its most frequent state that differs from
   the previous segment's; a segment the graph cut separates from a run of one state
   becomes a state of its own when one recording is segmented and ``n_states`` is not
   given. With several recordings a state is what the joint clustering finds recurring,
   so such a regime change is dropped and labels agree across recordings; only in a
   recording whose jump model fits does a segment between jumps become a state of its own
   (a jump is evidence enough). The change
   points are then refined within ``w / 2`` steps (a window-centred descriptor changes
   over the ``w`` steps around a change, so the change lies within half a window of where
   the labels switch) on the scaled signal
   (:func:`~segpromp.segmentation.spectral.refine_boundaries`), again only where two
   lines fit (misfit at most 4): lines locate a jump, not the switch between two smooth
   motions. Slivers shorter than ``min_duration / 2`` that the refinement leaves are merged.
   In a recording whose jump model fits nothing is refined (lines fit near any step of
   such a recording, and draw boundaries away from the jumps the scan placed).

Memory is ``O(T·k)``: no ``T x T`` matrix is built anywhere (the raw-window graph links at
most 2000 query windows to at most 20 000 windows, thinned evenly on long recordings).
"""

from __future__ import annotations

import math
import sys
import warnings
from typing import Any

import numpy as np

from .._optional import require
from .._validation import check_int, check_random_state, check_real
from ..exceptions import ValidationError
from .base import BaseSegmenter, labels_to_change_points, merge_short_segments

__all__ = ["DeepSegmenter", "manifold_penalty", "dominant_period"]

_RESAMPLED = 24  # points per channel and window fed to the autoencoder (at most)
_LANDMARKS = 800  # most hidden states the spectral graph is built on (evenly spaced in time)
_MAX_QUERIES = 2000  # most query windows of a raw-window graph (segmentation.cuts)
_MAX_DATABASE = 20000  # most windows a query window may be linked to
_LINE_MISFIT = 4.0  # lines test and refine a boundary only where they fit to within 4x the noise variance


def _torch() -> Any:
    return require("torch", "deep", "DeepSegmenter")


def dominant_period(recordings: list[np.ndarray]) -> int:
    """Dominant period (in steps) of z-scored recordings: the highest power-spectrum peak.

    The per-channel periodograms of every recording (mean removed) are summed on the
    frequency grid of the shortest recording; frequencies below two cycles per
    recording are ignored. Returns ``T_min // 2`` when no such frequency has power.

    Parameters
    ----------
    recordings : list of ndarray, each (T_i, D)
    """
    n = min(r.shape[0] for r in recordings)
    freqs = np.fft.rfftfreq(n)
    power = np.zeros(freqs.size)
    for rec in recordings:
        for start in range(0, rec.shape[0] - n + 1, n):
            part = rec[start : start + n]
            spectrum = np.abs(np.fft.rfft(part - part.mean(axis=0), axis=0)) ** 2
            power += spectrum.sum(axis=1)
    valid = freqs >= 2.0 / n
    if not np.any(valid) or not np.any(power[valid] > 0):
        return max(1, n // 2)
    best = freqs[valid][np.argmax(power[valid])]
    return int(round(1.0 / best))


def manifold_penalty(embedding: Any, neighbors: Any, weights: Any) -> Any:
    """The manifold term ``‖∇_M f(x)‖²`` of eq. (1), estimated on a kNN graph.

    With ``f_i`` the embedding of window ``i`` (a row of ``embedding``), ``j ∈ N(i)`` its
    graph neighbours and ``W_ij`` their weights, this returns the graph-Laplacian
    smoothness normalised by the edge weight and by the embedding's spread::

        S = [Σ_i Σ_{j∈N(i)} W_ij ‖f_i - f_j‖² / Σ_i Σ_{j∈N(i)} W_ij] / [2 Σ_d Var(f_d)]

    i.e. the weighted mean squared difference across an edge, relative to that between
    two independent random rows (``2 Σ_d Var(f_d)``, the variance over the rows given).
    It is 0 for an embedding constant along every edge and about 1 for one unrelated to
    the graph; shrinking the embedding does not lower it. ``Σ W_ij ‖f_i - f_j‖²`` is
    ``2 tr(Fᵀ L F)`` for the (symmetrised) graph Laplacian ``L = D - W``.

    Parameters
    ----------
    embedding : torch.Tensor, shape (n, d)
        Embeddings of the ``n`` nodes ``i`` and, stacked below them, of their neighbours:
        rows ``n0 .. n0 + n0·k`` hold ``f_j`` for ``neighbors`` in row-major order, where
        ``n0 = n / (k + 1)``.
    neighbors : torch.Tensor or ndarray, shape (n0, k)
        Only its shape is used (the neighbours' embeddings are already stacked).
    weights : torch.Tensor, shape (n0, k)
        Non-negative edge weights ``W_ij``.

    Returns
    -------
    torch.Tensor, scalar
    """
    torch = _torch()
    n0, k = tuple(neighbors.shape)
    f_i = embedding[:n0]
    f_j = embedding[n0:].reshape(n0, k, -1)
    w = torch.as_tensor(weights, dtype=embedding.dtype, device=embedding.device)
    edge = ((f_i[:, None, :] - f_j) ** 2).sum(dim=-1)
    mean_edge = (w * edge).sum() / w.sum().clamp_min(1e-12)
    spread = 2.0 * embedding.var(dim=0, unbiased=False).sum()
    return mean_edge / spread.clamp_min(1e-12)


def _knn_graph(x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """kNN indices ``(n, k)`` and self-tuning weights ``exp(-d_ij² / (σ_i σ_j))``, σ_i = k-th distance."""
    from sklearn.neighbors import NearestNeighbors

    dist, index = NearestNeighbors(n_neighbors=k + 1).fit(x).kneighbors(x)
    dist, index = dist[:, 1:], index[:, 1:]
    sigma = np.maximum(dist[:, -1], 1e-12)
    weights = np.exp(-(dist**2) / (sigma[:, None] * sigma[index]))
    return index, weights


class _Windows:
    """Low-pass filtered, resampled windows of one scaled recording, centred every ``stride`` steps."""

    def __init__(self, x: np.ndarray, window: int, stride: int) -> None:
        from scipy.ndimage import uniform_filter1d

        self.n_points = min(window, _RESAMPLED)
        box = max(1, int(round(window / self.n_points)))
        self.smooth = uniform_filter1d(x, size=box, axis=0, mode="nearest") if box > 1 else x
        # the sample nearest the middle of each of L equal parts of the window: L distinct steps
        offsets = np.floor((np.arange(self.n_points) + 0.5) * (window / self.n_points)).astype(np.intp)
        self.offsets = offsets - window // 2
        self.centres = np.arange(0, x.shape[0], stride, dtype=np.intp)

    def __len__(self) -> int:
        return self.centres.size

    def get(self, rows: np.ndarray) -> np.ndarray:
        """Windows ``rows`` (indices into ``centres``) as an ``(len(rows), L·D)`` float32 array."""
        idx = np.clip(self.centres[rows][:, None] + self.offsets[None, :], 0, self.smooth.shape[0] - 1)
        win = self.smooth[idx]  # (n, L, D)
        level = win.mean(axis=1)
        ramp = np.linspace(-1.0, 1.0, win.shape[1])
        slope = np.einsum("l,nld->nd", ramp, win) / np.sum(ramp**2)
        detr = win - level[:, None] - slope[:, None] * ramp[None, :, None]
        mag = np.abs(np.fft.rfft(detr, axis=1))[:, 1:] / win.shape[1]
        return np.concatenate([level, slope, mag.reshape(len(rows), -1)], axis=1).astype(np.float32)


class _Progress:
    """A one-line progress bar on stderr (silent when disabled)."""

    def __init__(self, enabled: bool, total: int, label: str) -> None:
        self.enabled, self.total, self.label, self.done = enabled, total, label, 0

    def step(self, info: str = "") -> None:
        self.done += 1
        if self.enabled:
            filled = int(20 * self.done / self.total)
            bar = "#" * filled + "-" * (20 - filled)
            sys.stderr.write(f"\rDeepSegmenter {self.label} [{bar}] {self.done}/{self.total} {info}   ")
            if self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()


class DeepSegmenter(BaseSegmenter):
    """Autoencoder + RNN + spectral clustering segmentation (paper section II.A, eqs. 1 and 2).

    See the module docstring for the full pipeline. Needs torch (``segpromp[deep]``):
    constructing the estimator without it raises an ImportError naming the extra.

    Parameters
    ----------
    n_states : int, optional
        Number of states; chosen by the eigengap when None. When given, no other state is
        created: a change point inside one state is dropped (as a regime change that the
        graph cut finds is whenever several recordings are segmented together, unless
        the recording's jump model fits).
    window : int, optional
        Window length in steps; the dominant period (clipped to ``[8, T_min / 20]``) when None.
    latent_dim : int
        Size of the autoencoder's embedding ``f(x)``.
    hidden_dim : int
        Size of each direction of the GRU's hidden state.
    manifold_weight : float
        ``λ`` of eq. (1).
    n_neighbors : int
        Neighbours per window in the manifold term's kNN graph.
    epochs : int
        Passes over the training windows (autoencoder) and, as many, over the
        training sub-sequences (RNN).
    batch_size : int
        Windows per autoencoder mini-batch.
    learning_rate : float
        Adam's step size.
    max_train_windows : int
        Most windows the autoencoder is trained on (a random subsample); every window is
        embedded afterwards.
    min_duration : int, optional
        Shortest segment in steps; when None, the larger of the window and 5 % of the
        shortest recording (a prior: a phase is not shorter than a twentieth of the
        recording; set it for recordings with many short phases). It does not apply to
        the jumps of a recording whose jump model fits: they are at least ``max(8, w / 2)``
        apart.
    alpha : float
        Family-wise level of the F-test that confirms a state switch on the raw signal
        (Bonferroni over the ``T`` steps), and the level a regime change inside a run of
        one state must reach besides ``cut_threshold``.
    jump_alpha : float
        Family-wise level of the jump scan (its statistic is calibrated, and Bonferroni
        over the steps and scales is conservative: on smooth noisy signals of 1000 steps
        scanned over 25 and 50 steps either side, the false-alarm rate is 0.03 at 0.05).
    cut_threshold : float
        Smallest ``z`` of a regime change in the raw-window graph (the scan statistic's
        z-score under its lag-conditional null, after variance inflation), and of a state
        switch confirmed by that graph.
    refine : bool
        Refine the change points on the raw signal.
    device : str
        Torch device for training and inference, e.g. ``"cpu"`` or ``"cuda"`` (falls back
        to the CPU with a warning when CUDA is not available).
    verbose : bool
        Show a progress bar on stderr while training.
    random_state : None, int or RandomState
        Seeds the subsampling, torch's initialisation and the clustering.

    Attributes
    ----------
    labels_, change_points_, segments_, n_states_, n_recordings_
        The common segmenter contract (see :class:`BaseSegmenter`).
    window_ : int
        Window length used.
    stride_ : int
        Step between window centres.
    embedding_ : ndarray or list of ndarray
        ``(n_windows, latent_dim)`` autoencoder embeddings, one row per window centre
        (every ``stride_`` steps), per recording.
    hidden_states_ : ndarray or list of ndarray
        ``(n_windows, 2·hidden_dim)`` GRU states ``[h→_t, h←_t]`` at the same centres.
    loss_history_ : dict
        Per-epoch training losses: ``"reconstruction"``, ``"manifold"`` and ``"rnn"``.
    jump_scan_ : JumpScan or None, or list of them
        The jump scan of each recording (:func:`~segpromp.segmentation.jumps.jump_scan`;
        None for a recording shorter than one window); where its ``model_fits`` and it found
        jumps, its jumps are change points, and the line F-test of the state switches is
        not made.
    """

    def __init__(
        self,
        n_states: int | None = None,
        window: int | None = None,
        latent_dim: int = 8,
        hidden_dim: int = 32,
        manifold_weight: float = 1.0,
        n_neighbors: int = 10,
        epochs: int = 20,
        batch_size: int = 256,
        learning_rate: float = 3e-3,
        max_train_windows: int = 2048,
        min_duration: int | None = None,
        alpha: float = 0.01,
        jump_alpha: float = 0.05,
        cut_threshold: float = 3.0,
        refine: bool = True,
        device: str = "cpu",
        verbose: bool = True,
        random_state: Any = None,
    ) -> None:
        _torch()  # fail at construction, naming the extra, when torch is missing
        self.n_states = n_states
        self.window = window
        self.latent_dim = latent_dim
        self.hidden_dim = hidden_dim
        self.manifold_weight = manifold_weight
        self.n_neighbors = n_neighbors
        self.epochs = epochs
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.max_train_windows = max_train_windows
        self.min_duration = min_duration
        self.alpha = alpha
        self.jump_alpha = jump_alpha
        self.cut_threshold = cut_threshold
        self.refine = refine
        self.device = device
        self.verbose = verbose
        self.random_state = random_state

    # ------------------------------------------------------------------ checks
    def _check_params(self, t_min: int) -> dict[str, Any]:
        p: dict[str, Any] = {}
        p["n_states"] = None if self.n_states is None else check_int(self.n_states, "n_states", minimum=1)
        if self.window is None:
            p["window"] = None
        else:
            p["window"] = check_int(self.window, "window", minimum=2, maximum=max(2, t_min // 2))
        p["latent_dim"] = check_int(self.latent_dim, "latent_dim", minimum=1)
        p["hidden_dim"] = check_int(self.hidden_dim, "hidden_dim", minimum=1)
        p["manifold_weight"] = check_real(self.manifold_weight, "manifold_weight", minimum=0.0)
        p["n_neighbors"] = check_int(self.n_neighbors, "n_neighbors", minimum=1)
        p["epochs"] = check_int(self.epochs, "epochs", minimum=1)
        p["batch_size"] = check_int(self.batch_size, "batch_size", minimum=2)
        p["learning_rate"] = check_real(self.learning_rate, "learning_rate", minimum=0.0, strict=True)
        p["max_train_windows"] = check_int(self.max_train_windows, "max_train_windows", minimum=2)
        p["min_duration"] = None if self.min_duration is None else check_int(self.min_duration, "min_duration", minimum=1)
        p["alpha"] = check_real(self.alpha, "alpha", minimum=0.0, maximum=1.0, strict=True)
        p["jump_alpha"] = check_real(self.jump_alpha, "jump_alpha", minimum=0.0, maximum=1.0, strict=True)
        p["cut_threshold"] = check_real(self.cut_threshold, "cut_threshold")
        if not isinstance(self.refine, (bool, np.bool_)):
            raise ValidationError(f"refine must be True or False, got {self.refine!r}")
        if not isinstance(self.verbose, (bool, np.bool_)):
            raise ValidationError(f"verbose must be True or False, got {self.verbose!r}")
        if not isinstance(self.device, str):
            raise ValidationError(f"device must be a torch device name such as 'cpu' or 'cuda', got {self.device!r}")
        return p

    def _resolve_device(self) -> Any:
        torch = _torch()
        try:
            device = torch.device(self.device)
        except (RuntimeError, TypeError) as exc:
            raise ValidationError(f"device must be a torch device name such as 'cpu' or 'cuda', got {self.device!r}") from exc
        if device.type == "cuda" and not torch.cuda.is_available():
            warnings.warn("device='cuda' was requested but CUDA is not available; using the CPU", RuntimeWarning, stacklevel=3)
            device = torch.device("cpu")
        return device

    # ------------------------------------------------------------------ fit
    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        torch = _torch()
        sizes = [r.shape[0] for r in recordings]
        t_min = min(sizes)
        p = self._check_params(t_min)
        device = self._resolve_device()
        rng = check_random_state(self.random_state)

        stacked = np.concatenate(recordings)
        mean = stacked.mean(axis=0)
        scale = stacked.std(axis=0)
        scale[scale <= 1e-12 * max(1.0, float(np.abs(mean).max()))] = 1.0  # constant channels stay 0
        scaled = [(r - mean) / scale for r in recordings]

        window = p["window"]
        if window is None:
            window = int(np.clip(dominant_period(scaled), 8, max(8, t_min // 20)))
            window = min(window, max(2, t_min // 2))
        stride = max(1, int(round(window / 5)))
        horizon = max(1, math.ceil(window / stride))
        self.window_, self.stride_ = window, stride
        windows = [_Windows(x, window, stride) for x in scaled]

        previous_det, previous_threads = torch.are_deterministic_algorithms_enabled(), torch.get_num_threads()
        torch.use_deterministic_algorithms(True, warn_only=True)
        torch.set_num_threads(1)  # the networks are small: one thread is fastest and reproducible
        try:
            torch.manual_seed(int(rng.randint(0, 2**31 - 1)))
            encoder, history = self._train_autoencoder(windows, p, device, rng)
            embeddings = [self._embed(encoder, w, device) for w in windows]
            stacked_e = np.concatenate(embeddings)
            e_mean, e_std = stacked_e.mean(axis=0), stacked_e.std(axis=0) + 1e-8
            embeddings = [(e - e_mean) / e_std for e in embeddings]
            rnn, rnn_history = self._train_rnn(embeddings, horizon, p, device, rng)
            hidden = [self._hidden(rnn, e, horizon, device) for e in embeddings]
        finally:
            torch.use_deterministic_algorithms(previous_det)
            torch.set_num_threads(previous_threads)
        history["rnn"] = rnn_history
        self.loss_history_ = history

        labels = self._cluster(scaled, hidden, horizon, window, stride, p, rng)
        single = len(recordings) == 1
        self.embedding_ = embeddings[0] if single else embeddings
        self.hidden_states_ = hidden[0] if single else hidden
        return labels

    def _train_autoencoder(
        self, windows: list[_Windows], p: dict[str, Any], device: Any, rng: np.random.RandomState
    ) -> tuple[Any, dict[str, list[float]]]:
        torch = _torch()
        nn = torch.nn
        counts = np.array([len(w) for w in windows])
        total = int(counts.sum())
        n_train = min(total, p["max_train_windows"])
        pick = np.sort(rng.choice(total, size=n_train, replace=False))
        owner = np.searchsorted(np.cumsum(counts), pick, side="right")
        local = pick - np.concatenate([[0], np.cumsum(counts)[:-1]])[owner]
        x_train = np.concatenate([windows[r].get(local[owner == r]) for r in range(len(windows))])
        x_mu, x_sd = x_train.mean(axis=0), x_train.std(axis=0) + 1e-6
        x_train = (x_train - x_mu) / x_sd  # every input feature on the same scale
        k = min(p["n_neighbors"], n_train - 1)
        index, weights = _knn_graph(x_train.astype(np.float64), k) if k >= 1 else (None, None)

        n_in = x_train.shape[1]
        width = max(32, min(128, 2 * n_in))
        encoder = nn.Sequential(nn.Linear(n_in, width), nn.Tanh(), nn.Linear(width, p["latent_dim"])).to(device)
        decoder = nn.Sequential(nn.Linear(p["latent_dim"], width), nn.Tanh(), nn.Linear(width, n_in)).to(device)
        optim = torch.optim.Adam([*encoder.parameters(), *decoder.parameters()], lr=p["learning_rate"])
        xt = torch.as_tensor(x_train, dtype=torch.float32, device=device)
        x_var = float(x_train.var(axis=0).mean()) + 1e-12
        it = torch.as_tensor(index, device=device) if index is not None else None
        wt = torch.as_tensor(weights, dtype=torch.float32, device=device) if weights is not None else None
        batch = min(p["batch_size"], n_train)
        history: dict[str, list[float]] = {"reconstruction": [], "manifold": []}
        progress = _Progress(self.verbose, p["epochs"], "autoencoder")
        for _ in range(p["epochs"]):
            order = torch.as_tensor(rng.permutation(n_train), device=device)
            recon_sum = manifold_sum = 0.0
            n_batches = 0
            for start in range(0, n_train - batch + 1, batch):
                rows = order[start : start + batch]
                xb = xt[rows]
                if it is not None and p["manifold_weight"] > 0:
                    nb = it[rows]
                    z = encoder(torch.cat([xb, xt[nb.reshape(-1)]]))
                    manifold = manifold_penalty(z, nb, wt[rows])  # eq. (1), second term
                    zb = z[:batch]
                else:
                    zb = encoder(xb)
                    manifold = torch.zeros((), device=device)
                recon = ((decoder(zb) - xb) ** 2).mean() / x_var  # eq. (1), first term
                loss = recon + p["manifold_weight"] * manifold
                optim.zero_grad()
                loss.backward()
                optim.step()
                recon_sum += float(recon.detach())
                manifold_sum += float(manifold.detach())
                n_batches += 1
            history["reconstruction"].append(recon_sum / n_batches)
            history["manifold"].append(manifold_sum / n_batches)
            progress.step(f"recon {history['reconstruction'][-1]:.3f} manifold {history['manifold'][-1]:.3f}")
        return (encoder.eval(), x_mu, x_sd), history

    @staticmethod
    def _embed(model: tuple[Any, np.ndarray, np.ndarray], windows: _Windows, device: Any, chunk: int = 8192) -> np.ndarray:
        torch = _torch()
        encoder, x_mu, x_sd = model
        out = []
        with torch.no_grad():
            for start in range(0, len(windows), chunk):
                rows = np.arange(start, min(len(windows), start + chunk))
                x = (windows.get(rows) - x_mu) / x_sd
                out.append(encoder(torch.as_tensor(x, dtype=torch.float32, device=device)).cpu().numpy())
        return np.concatenate(out).astype(np.float64)

    def _train_rnn(
        self, embeddings: list[np.ndarray], horizon: int, p: dict[str, Any], device: Any, rng: np.random.RandomState
    ) -> tuple[Any, list[float]]:
        torch = _torch()
        model = _SequenceModel(embeddings[0].shape[1], p["hidden_dim"]).to(device)
        optim = torch.optim.Adam(model.parameters(), lr=p["learning_rate"])
        n_min = min(e.shape[0] for e in embeddings)
        seq_len = min(n_min, 16 * horizon + 2 * horizon)
        counts = np.array([e.shape[0] - seq_len + 1 for e in embeddings])
        total = int(counts.sum())
        n_seq = 32
        history: list[float] = []
        progress = _Progress(self.verbose, p["epochs"], "RNN        ")
        if seq_len <= horizon:
            for _ in range(p["epochs"]):
                history.append(0.0)
                progress.step()
            return model.eval(), history
        per_epoch = max(1, min(8, total // (n_seq * seq_len) + 1))
        for _ in range(p["epochs"]):
            loss_sum = 0.0
            for _ in range(per_epoch):
                pick = rng.randint(0, total, size=n_seq)
                owner = np.searchsorted(np.cumsum(counts), pick, side="right")
                start = pick - np.concatenate([[0], np.cumsum(counts)[:-1]])[owner]
                seqs = np.stack([embeddings[o][s : s + seq_len] for o, s in zip(owner, start)])
                e = torch.as_tensor(seqs, dtype=torch.float32, device=device)
                forward, backward = model(e)
                loss = ((forward[:, :-horizon] - e[:, horizon:]) ** 2).mean() + (
                    (backward[:, horizon:] - e[:, :-horizon]) ** 2
                ).mean()
                optim.zero_grad()
                loss.backward()
                optim.step()
                loss_sum += float(loss.detach())
            history.append(loss_sum / per_epoch)
            progress.step(f"loss {history[-1]:.3f}")
        return model.eval(), history

    @staticmethod
    def _hidden(model: Any, embedding: np.ndarray, horizon: int, device: Any, chunk: int = 512) -> np.ndarray:
        """Hidden states of the whole sequence, from overlapping chunks run as one batch."""
        torch = _torch()
        n = embedding.shape[0]
        pad = 4 * horizon
        n_chunks = max(1, math.ceil(n / chunk))
        padded = np.concatenate(
            [np.repeat(embedding[:1], pad, 0), embedding, np.repeat(embedding[-1:], pad + n_chunks * chunk - n, 0)]
        )
        starts = np.arange(n_chunks) * chunk
        batch = np.stack([padded[s : s + chunk + 2 * pad] for s in starts])
        out = []
        with torch.no_grad():
            for b in range(0, n_chunks, 256):
                states = model.states(torch.as_tensor(batch[b : b + 256], dtype=torch.float32, device=device))
                out.append(states[:, pad : pad + chunk].cpu().numpy())
        return np.concatenate(out).reshape(n_chunks * chunk, -1)[:n].astype(np.float64)

    def _cluster(
        self,
        scaled: list[np.ndarray],
        hidden: list[np.ndarray],
        horizon: int,
        window: int,
        stride: int,
        p: dict[str, Any],
        rng: np.random.RandomState,
    ) -> list[np.ndarray]:
        from scipy.ndimage import uniform_filter1d

        from .cuts import graph_cut_change_points
        from .spectral import refine_boundaries, spectral_state_labels

        # average the states over one window: removes the within-period oscillation
        features = [uniform_filter1d(h, size=horizon, axis=0, mode="nearest") for h in hidden]
        learned = _standardised_block(np.concatenate(features))
        raw = _standardised_block(np.concatenate(_raw_features(scaled, stride)))
        joint = np.concatenate([learned, raw], axis=1)
        seed = int(rng.randint(0, 2**31 - 1))
        cluster = dict(random_state=seed, max_landmarks=_LANDMARKS)
        window_labels, info = spectral_state_labels(joint, n_states=p["n_states"], **cluster)  # eq. (2)
        if p["n_states"] is None:
            n_states = _relative_eigengap(info["eigenvalues"])
            if n_states != info["n_states"]:
                window_labels, info = spectral_state_labels(joint, n_states=n_states, **cluster)
        self.spectral_info_ = info
        window_labels = np.split(np.asarray(window_labels), np.cumsum([h.shape[0] for h in hidden])[:-1])
        if p["min_duration"] is not None:
            min_duration = p["min_duration"]
        else:  # a phase lasts at least one window and 5 % of the shortest recording
            min_duration = max(window, min(h.shape[0] * stride for h in hidden) // 20)
        if p["n_states"] is None:
            window_labels = _end_phases_apart(window_labels, joint, horizon, math.ceil(min_duration / stride))
        labels, scans = [], []
        # a regime the clustering merged becomes a new state only in a single recording, or at
        # the jumps of a recording whose jump model fits: with several recordings, a state is
        # otherwise what the joint clustering finds recurring (and n_states is always kept)
        next_state = int(max(lab.max() for lab in window_labels)) + 1 if p["n_states"] is None else None
        for rec, lab in zip(scaled, window_labels):
            n = rec.shape[0]
            graph = dict(  # the raw-window graph of segmentation.cuts, at the window centres
                window=window, step=max(stride, math.ceil(n / _MAX_QUERIES)),
                database_step=max(1, math.ceil(n / _MAX_DATABASE)),
            )
            # each step takes the label of its nearest window centre
            runs = lab[np.minimum((np.arange(n) + stride // 2) // stride, lab.size - 1)]
            step_labels = merge_short_segments(runs, min_duration)
            jumps = _scan_jumps(rec, window, min_duration, p["jump_alpha"])
            scans.append(jumps)
            # a smooth noisy recording without a jump is left to the state switches (a change of
            # speed between smooth moves is not a jump, and the line F-test sees it)
            by_jumps = jumps is not None and jumps.model_fits and jumps.change_points.size > 0
            switches = labels_to_change_points(step_labels)
            if by_jumps:  # piecewise smooth with occasional jumps: the scan replaces the F-test
                by_graph = _confirmed_switches(rec, switches, window, graph, p, level_test=False)
                state_cps = _union_change_points(jumps.change_points, by_graph, tolerance=window)
            else:
                state_cps = _confirmed_switches(rec, switches, window, graph, p, lines_must_fit=len(scaled) == 1)
            cut_cps, cut_z = graph_cut_change_points(rec, min_size=min_duration, threshold=p["cut_threshold"], **graph)
            cut_cps = _cuts_the_states_allow(cut_cps, cut_z, runs, min_duration, p["alpha"] / n)
            cps = _union_change_points(state_cps, cut_cps, tolerance=window)
            if next_state is not None and (len(scaled) == 1 or by_jumps):
                step_labels, next_state = _label_segments(step_labels, cps, next_state)
            else:
                step_labels, _ = _label_segments(step_labels, cps, None)
            cps = labels_to_change_points(step_labels)  # less any dropped regime change
            if self.refine and cps.size and not by_jumps:  # the scan already placed its jumps
                refined = refine_boundaries(rec, cps, radius=max(1, window // 2), max_misfit=_LINE_MISFIT)
                # refinement moves a boundary by at most w / 2: only slivers it leaves are merged
                step_labels = merge_short_segments(_relabel_at(step_labels, cps, refined), max(1, min_duration // 2))
            labels.append(step_labels)
        self.jump_scan_ = scans[0] if len(scans) == 1 else scans
        return labels


def _scan_jumps(rec: np.ndarray, window: int, min_duration: int, alpha: float) -> Any:
    """The jump scan of one recording over ``max(8, w / 2)`` steps (resolution) and twice that
    (power); None when the recording is shorter than the stretch."""
    from .jumps import jump_scan

    radius = max(8, window // 2)  # at least 5 residual degrees of freedom per side
    if 2 * radius > rec.shape[0]:
        return None
    return jump_scan(rec, radius=radius, alpha=alpha, min_size=min_duration, n_scales=2)


def _end_phases_apart(
    window_labels: list[np.ndarray], features: np.ndarray, overlap: int, min_windows: int
) -> list[np.ndarray]:
    """Window labels where an unmatched phase at either end of a recording is a state of its own.

    A phase at an end of a recording that is shorter than about two windows escapes both the
    clustering (its few windows make no cluster of their own among their ``k`` neighbours)
    and the raw-window graph (it holds no two windows apart from each other). Its windows
    then sit in a state they do not resemble: each window's distance to the nearest window
    of its own state that does not overlap it (at least ``overlap`` window centres away, or
    in another recording; the matrix profile within the state) lies beyond Tukey's
    far-out fence of that state's distances, ``Q3 + 3 IQR``. Such windows are *discords*.
    The run of discords that starts a recording, or ends it, becomes a new state when it
    lasts at least ``min_windows`` windows and is not the whole recording. A phase that
    recurs, in the recording or in another one fitted with it, finds its match and stays.
    """
    from sklearn.neighbors import NearestNeighbors

    states = np.concatenate(window_labels)
    recording = np.concatenate([np.full(lab.size, i) for i, lab in enumerate(window_labels)])
    position = np.concatenate([np.arange(lab.size) for lab in window_labels])
    discord = np.zeros(states.size, dtype=bool)
    for state in np.unique(states):
        idx = np.flatnonzero(states == state)
        # the 2·overlap + 1 nearest may all overlap the window: one more is enough
        search = NearestNeighbors(n_neighbors=min(idx.size, 2 * overlap + 2)).fit(features[idx])
        dist, near = search.kneighbors(features[idx])
        other_recording = recording[idx][near] != recording[idx][:, None]
        apart = other_recording | (np.abs(position[idx][near] - position[idx][:, None]) >= overlap)
        profile = np.where(apart, dist, np.inf).min(axis=1)
        matched = profile[np.isfinite(profile)]
        if matched.size == 0:
            continue
        q1, q3 = np.percentile(matched, [25, 75])
        discord[idx] = profile > q3 + 3.0 * (q3 - q1)

    def leading_run(flags: np.ndarray) -> int:
        return flags.size if flags.all() else int(np.argmin(flags))

    out = [lab.copy() for lab in window_labels]
    new_state = int(states.max()) + 1
    for lab, unmatched in zip(out, np.split(discord, np.cumsum([lab.size for lab in window_labels])[:-1])):
        head, tail = leading_run(unmatched), leading_run(unmatched[::-1])
        if min_windows <= head < lab.size:
            lab[:head] = new_state
            new_state += 1
        if min_windows <= tail < lab.size:
            lab[lab.size - tail :] = new_state
            new_state += 1
    return out


def _cuts_the_states_allow(cuts: np.ndarray, z: np.ndarray, states: np.ndarray, reach: int, level: float) -> np.ndarray:
    """The regime changes ``cuts`` (graph ``z`` each) that the learned states leave open.

    A cut where the per-step ``states`` (before short runs are merged) within ``reach``
    steps either side are all one state lies inside a run that the clustering, at the
    number of states it chose, calls one phase: the graph's evidence must then also clear
    the one-sided Gaussian quantile at ``level`` (the F-test's family-wise ``alpha / T``,
    Bonferroni over the steps), not only ``cut_threshold``. Elsewhere every cut is kept.
    """
    from scipy.stats import norm

    limit = float(norm.isf(level))
    one_state = np.array([np.unique(states[max(0, c - reach) : c + reach + 1]).size == 1 for c in cuts], dtype=bool)
    return cuts[~one_state | (z > limit)].astype(np.intp)


def _standardised_block(features: np.ndarray) -> np.ndarray:
    """Columns z-scored, then divided by ``sqrt(n_columns)``: the block's total variance is 1."""
    z = (features - features.mean(axis=0)) / (features.std(axis=0) + 1e-12)
    return z / math.sqrt(features.shape[1])


def _raw_features(scaled: list[np.ndarray], stride: int) -> list[np.ndarray]:
    """Raw-signal descriptors at the window centres (every ``stride`` steps) of each recording.

    With ``w0 = max(2, stride)``: the phase-invariant amplitude of
    :func:`~segpromp.segmentation.spectral.quadrature_amplitude` (local level and slope over
    ``w0``, its frequency pooled over the recordings), running-median filtered over
    ``4 w0 + 1`` steps, and :func:`~segpromp.segmentation.spectral.window_features` (level,
    slope, spread about the trend) over ``2 w0`` steps. A jump puts a spike into the local
    slope of every window that straddles it, ``w0`` steps wide; a mean would smear the
    spike into a short false phase, the median of a filter four times as long removes it.
    """
    from .spectral import _running_median, quadrature_amplitude, window_features

    w0 = max(2, stride)
    d = scaled[0].shape[1]
    base = np.concatenate([window_features(x, [w0]) for x in scaled])
    amplitude = quadrature_amplitude(base[:, :d], base[:, d : 2 * d] / w0)
    out = []
    for x, a in zip(scaled, np.split(amplitude, np.cumsum([x.shape[0] for x in scaled])[:-1])):
        per_step = np.concatenate(
            [_running_median(a, 4 * w0 + 1), window_features(x, [2 * w0])], axis=1
        )
        out.append(per_step[::stride])
    return out


def _relative_eigengap(eigenvalues: np.ndarray) -> int:
    """Number of states ``K >= 2`` maximising ``λ_{K+1} / λ_K`` (1 when fewer than 3 eigenvalues)."""
    lam = np.asarray(eigenvalues, dtype=np.float64)
    if lam.size < 3:
        return 1
    ratios = lam[2:] / np.maximum(lam[1:-1], 1e-3)
    return int(np.argmax(ratios)) + 2


def _confirmed_switches(
    rec: np.ndarray,
    cps: np.ndarray,
    window: int,
    graph: dict[str, int],
    p: dict[str, Any],
    lines_must_fit: bool = True,
    level_test: bool = True,
) -> np.ndarray:
    """The state switches ``cps`` that the data confirm.

    A switch is confirmed by the raw signal's F-test (a change of level or slope) where two
    lines fit the signal around it (or anywhere, unless ``lines_must_fit``). The others are
    tested on the raw-window graph (a change of shape, frequency or amplitude) by backward
    elimination: a switch ``c`` between the remaining switches ``a`` and ``b`` scores the
    graph statistic of ``[a, b)`` split at ``c``, and the lowest-scoring switch is dropped
    while its score is at most ``cut_threshold``; its neighbours are then scored again on
    the longer stretch. Each stretch holds only the switch's two neighbouring phases, so
    states that recur along the recording are compared pairwise. The graph needs two
    windows either side, so the stretch reaches past ``a`` and ``b`` where they are closer;
    only a phase shorter than that at an end of the recording stays out of its reach
    (its windows have no neighbours of their own), and there the F-test alone decides.
    Without ``level_test`` the F-test is not made (the jump scan has taken its place) and
    only the graph confirms.
    """
    from .cuts import split_statistic
    from .spectral import prune_boundaries, two_line_misfit

    if cps.size == 0:
        return cps
    by_level = set(prune_boundaries(rec, cps, radius=window, alpha=p["alpha"]).tolist()) if level_test else set()
    n = rec.shape[0]
    bounds = [0, *(int(c) for c in cps), n]
    fixed = {
        c
        for lo, c, hi in zip(bounds[:-2], bounds[1:-1], bounds[2:])
        if c in by_level
        and (not lines_must_fit or two_line_misfit(rec, c, radius=max(1, window // 2), lo=lo, hi=hi) <= _LINE_MISFIT)
    }

    def score(lo: int, c: int, hi: int) -> float:
        if c in fixed:
            return np.inf
        if min(c, n - c) < 2 * window:  # an end phase the graph cannot test
            return np.inf if c in by_level else -np.inf
        lo, hi = min(lo, c - 2 * window), max(hi, c + 2 * window)
        return split_statistic(rec, split=c, lo=lo, hi=hi, **graph)

    scores: dict[tuple[int, int, int], float] = {}
    while len(bounds) > 2:
        triples = list(zip(bounds[:-2], bounds[1:-1], bounds[2:]))
        for triple in triples:
            if triple not in scores:
                scores[triple] = score(*triple)
        current = [scores[triple] for triple in triples]
        weakest = int(np.argmin(current))
        if current[weakest] > p["cut_threshold"]:
            break
        del bounds[weakest + 1]
    return np.asarray(bounds[1:-1], dtype=np.intp)


def _union_change_points(preferred: np.ndarray, others: np.ndarray, tolerance: int) -> np.ndarray:
    """Sorted union of two change-point sets; one of ``others`` within ``tolerance`` of a ``preferred`` one is dropped."""
    extra = [c for c in others if preferred.size == 0 or np.min(np.abs(preferred - c)) >= tolerance]
    return np.unique(np.concatenate([preferred, np.asarray(extra, dtype=np.intp)])).astype(np.intp)


def _label_segments(
    labels: np.ndarray, change_points: np.ndarray, next_state: int | None
) -> tuple[np.ndarray, int | None]:
    """One state per segment between ``change_points``: its most frequent state in ``labels``
    that differs from the previous segment's. A segment with no such state becomes a new
    state (``next_state``, counting up), or joins the previous segment when ``next_state``
    is None. Returns the labels and the next unused state."""
    bounds = np.concatenate([[0], change_points, [labels.size]]).astype(np.intp)
    out = np.empty_like(labels)
    previous = None
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        states, counts = np.unique(labels[lo:hi], return_counts=True)
        others = [int(st) for st in states[np.argsort(-counts, kind="stable")] if st != previous]
        if others:
            state = others[0]
        elif next_state is None:
            state = previous
        else:
            state, next_state = next_state, next_state + 1
        out[lo:hi] = state
        previous = state
    return out, next_state


def _relabel_at(labels: np.ndarray, old_cps: np.ndarray, new_cps: np.ndarray) -> np.ndarray:
    """Move the change points ``old_cps`` of ``labels`` to ``new_cps``, keeping each segment's label."""
    bounds = np.concatenate([[0], old_cps, [labels.size]])
    seg_labels = labels[bounds[:-1]]
    new_bounds = np.concatenate([[0], new_cps, [labels.size]])
    return np.repeat(seg_labels, np.diff(new_bounds)).astype(np.intp)


def _sequence_model_class() -> Any:
    torch = _torch()
    nn = torch.nn

    class SequenceModel(nn.Module):
        """Bidirectional GRU with linear read-outs predicting the embedding ahead / behind."""

        def __init__(self, n_in: int, hidden: int) -> None:
            super().__init__()
            self.gru = nn.GRU(n_in, hidden, batch_first=True, bidirectional=True)
            self.ahead = nn.Linear(hidden, n_in)
            self.behind = nn.Linear(hidden, n_in)
            self.hidden = hidden

        def states(self, e: Any) -> Any:
            return self.gru(e)[0]

        def forward(self, e: Any) -> tuple[Any, Any]:
            h = self.states(e)
            return self.ahead(h[..., : self.hidden]), self.behind(h[..., self.hidden :])

    return SequenceModel


def _SequenceModel(n_in: int, hidden: int) -> Any:
    return _sequence_model_class()(n_in, hidden)
