"""The networks of the deep segmenter and their training (paper section II.A; needs torch).

* the window **autoencoder** with the manifold term of eq. (1),
  ``L = L_recon + λ ‖∇_M f(x)‖²``: ``L_recon`` is the mean squared reconstruction error
  divided by the mean input variance; the manifold term is the graph-Laplacian smoothness
  of the encoder ``f`` on the k-nearest-neighbour graph of the training windows
  (:func:`manifold_penalty`), with self-tuning weights ``W_ij = exp(-‖x_i - x_j‖² / (σ_i σ_j))``;
* the **RNN**: a bidirectional GRU over the standardised embeddings whose forward state
  ``h→_t`` predicts the embedding one window ahead and whose backward state ``h←_t`` the
  embedding one window behind, so ``h_t = [h→_t, h←_t]`` summarises the motion before and
  after ``t``. It is trained on random sub-sequences and run on overlapping chunks in one batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._optional import require
from ..._progress import progress
from ..features import Windows

__all__ = ["Training", "manifold_penalty", "train_autoencoder", "embed", "train_rnn", "hidden_states"]


N_NEIGHBORS = 10  # neighbours per window in the manifold term's graph
BATCH_SIZE = 256  # windows per autoencoder mini-batch
LEARNING_RATE = 3e-3  # Adam's step size, for both networks
MAX_TRAIN_WINDOWS = 2048  # the autoencoder trains on a random subsample; every window is embedded


@dataclass(frozen=True)
class Training:
    """What the user sets of the networks: sizes, the eq. (1) weight λ, epochs, progress display."""

    latent_dim: int
    hidden_dim: int
    manifold_weight: float
    epochs: int
    verbose: bool


def torch_module() -> Any:
    """torch, or an ImportError naming the ``deep`` extra."""
    return require("torch", "deep", "DeepSegmenter")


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
    torch = torch_module()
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


def train_autoencoder(
    windows: list[Windows], settings: Training, device: Any, rng: np.random.RandomState
) -> tuple[Any, dict[str, list[float]]]:
    """Train the window autoencoder with the eq. (1) loss on at most ``MAX_TRAIN_WINDOWS`` random windows.

    Returns the encoder (with the input standardisation) and the per-epoch losses
    ``"reconstruction"`` and ``"manifold"``.
    """
    torch = torch_module()
    nn = torch.nn
    counts = np.array([len(w) for w in windows])
    total = int(counts.sum())
    n_train = min(total, MAX_TRAIN_WINDOWS)
    pick = np.sort(rng.choice(total, size=n_train, replace=False))
    owner = np.searchsorted(np.cumsum(counts), pick, side="right")
    local = pick - np.concatenate([[0], np.cumsum(counts)[:-1]])[owner]
    x_train = np.concatenate([windows[r].get(local[owner == r]) for r in range(len(windows))])
    x_mu, x_sd = x_train.mean(axis=0), x_train.std(axis=0) + 1e-6
    x_train = (x_train - x_mu) / x_sd  # every input feature on the same scale
    k = min(N_NEIGHBORS, n_train - 1)
    index, weights = _knn_graph(x_train.astype(np.float64), k) if k >= 1 else (None, None)

    n_in = x_train.shape[1]
    width = max(32, min(128, 2 * n_in))
    encoder = nn.Sequential(nn.Linear(n_in, width), nn.Tanh(), nn.Linear(width, settings.latent_dim)).to(device)
    decoder = nn.Sequential(nn.Linear(settings.latent_dim, width), nn.Tanh(), nn.Linear(width, n_in)).to(device)
    optim = torch.optim.Adam([*encoder.parameters(), *decoder.parameters()], lr=LEARNING_RATE)
    xt = torch.as_tensor(x_train, dtype=torch.float32, device=device)
    x_var = float(x_train.var(axis=0).mean()) + 1e-12
    it = torch.as_tensor(index, device=device) if index is not None else None
    wt = torch.as_tensor(weights, dtype=torch.float32, device=device) if weights is not None else None
    batch = min(BATCH_SIZE, n_train)
    history: dict[str, list[float]] = {"reconstruction": [], "manifold": []}
    bar = progress(settings.epochs, "DeepSegmenter autoencoder", enabled=settings.verbose, unit="epoch")
    for _ in range(settings.epochs):
        order = torch.as_tensor(rng.permutation(n_train), device=device)
        recon_sum = manifold_sum = 0.0
        n_batches = 0
        for start in range(0, n_train - batch + 1, batch):
            rows = order[start : start + batch]
            xb = xt[rows]
            if it is not None and settings.manifold_weight > 0:
                nb = it[rows]
                z = encoder(torch.cat([xb, xt[nb.reshape(-1)]]))
                manifold = manifold_penalty(z, nb, wt[rows])  # eq. (1), second term
                zb = z[:batch]
            else:
                zb = encoder(xb)
                manifold = torch.zeros((), device=device)
            recon = ((decoder(zb) - xb) ** 2).mean() / x_var  # eq. (1), first term
            loss = recon + settings.manifold_weight * manifold
            optim.zero_grad()
            loss.backward()
            optim.step()
            recon_sum += float(recon.detach())
            manifold_sum += float(manifold.detach())
            n_batches += 1
        history["reconstruction"].append(recon_sum / n_batches)
        history["manifold"].append(manifold_sum / n_batches)
        bar.set_postfix_str(f"recon {history['reconstruction'][-1]:.3f} manifold {history['manifold'][-1]:.3f}", refresh=False)
        bar.update()
    bar.close()
    return (encoder.eval(), x_mu, x_sd), history

def embed(model: tuple[Any, np.ndarray, np.ndarray], windows: Windows, device: Any, chunk: int = 8192) -> np.ndarray:
    """The embedding ``f(x)`` of every window, ``(n_windows, latent_dim)``."""
    torch = torch_module()
    encoder, x_mu, x_sd = model
    out = []
    with torch.no_grad():
        for start in range(0, len(windows), chunk):
            rows = np.arange(start, min(len(windows), start + chunk))
            x = (windows.get(rows) - x_mu) / x_sd
            out.append(encoder(torch.as_tensor(x, dtype=torch.float32, device=device)).cpu().numpy())
    return np.concatenate(out).astype(np.float64)

def train_rnn(
    embeddings: list[np.ndarray], horizon: int, settings: Training, device: Any, rng: np.random.RandomState
) -> tuple[Any, list[float]]:
    """Train the bidirectional GRU to predict the embedding ``horizon`` windows ahead and behind.

    Returns the model and the per-epoch losses.
    """
    torch = torch_module()
    model = _sequence_model_class()(embeddings[0].shape[1], settings.hidden_dim).to(device)
    optim = torch.optim.Adam(model.parameters(), lr=LEARNING_RATE)
    n_min = min(e.shape[0] for e in embeddings)
    seq_len = min(n_min, 16 * horizon + 2 * horizon)
    counts = np.array([e.shape[0] - seq_len + 1 for e in embeddings])
    total = int(counts.sum())
    n_seq = 32
    history: list[float] = []
    if seq_len <= horizon:  # sequences too short to predict across: nothing to learn
        return model.eval(), [0.0] * settings.epochs
    bar = progress(settings.epochs, "DeepSegmenter RNN", enabled=settings.verbose, unit="epoch")
    per_epoch = max(1, min(8, total // (n_seq * seq_len) + 1))
    for _ in range(settings.epochs):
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
        bar.set_postfix_str(f"loss {history[-1]:.3f}", refresh=False)
        bar.update()
    bar.close()
    return model.eval(), history

def hidden_states(model: Any, embedding: np.ndarray, horizon: int, device: Any, chunk: int = 512) -> np.ndarray:
    """Hidden states ``[h→_t, h←_t]`` of the whole sequence, from overlapping chunks run as one batch."""
    torch = torch_module()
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



def _sequence_model_class() -> Any:
    torch = torch_module()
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

