"""Issue 14 experiments: other boundary stages on DeepSegmenter's own features, every suite.

DeepSegmenter (``random_state=0``) is fitted once per recording of the seven suites of
``segmentation.py``; its stage-3 output (the clustered window features and the window states)
is kept, and each variant below replaces only what turns them into change points:

* ``current``: the library's boundary stage since 2026-12-23: the window states cut into the phases
  of least description length, each a distribution over the states (Krichevsky–Trofimov code, one
  draw per ``τ = h / 2`` windows, ``log(n / τ)`` per change point, every phase at least one window),
  named by type (``boundaries.regime_paths``);
* ``nearest_windows``: ``current`` with each window's nearest window (in the clustered features, at least
  one window away) in the same description length, one draw per window, inside its phase or not, its position coded as
  exchangeable or local, whichever is shorter, neighbouring phases kept apart in their names
  (``DeepSegmenter(nearest_windows=True)``; the grating demos fitted at once are scored with it too);
* ``previous_stage``: the library's stage until 2026-12-23 (``state_path.py``): first the state path of
  minimum description length (each state a Gaussian over the features, ``τ = 2 h``, a change point
  ``log(n / τ) + log(K − 1)``, the windows within half a window of either end, which read padding,
  costing the same in every state), then its runs grouped into regimes by the same code as
  ``current``, each named after its most frequent state;
* ``majority_named``: ``current`` with each phase named after its most frequent state instead of its
  type (neighbouring phases that share that state become one);
* ``regime_mixture``: states and phases in one description length: every row's state free (the
  Gaussian code of its features plus its phase's code of the state), the phases as ``current``,
  minimised alternately from the clustering's labels;
* ``path_only``: the previous stage's state path alone, without regimes (the library's stage before regimes);
* ``penalty_x3``: ``current`` with three times the change-point code length;
* ``free_means_chi2``: a change in the mean of the features, whitened by their lag-one-window
  differences, each segment its own mean, penalty the χ² false-alarm level ``½ χ²_F(α / n_eff)``
  (α = 0.01), solved exactly (ruptures ``KernelCPD(kernel="linear")``);
* ``occupancy``: ``current`` with every phase its own name (its own implementation, without pruning:
  a check of the library's search);
* ``relative_eigengap``: the library's number of states until 2026-12-21, ``argmax_K λ_{K+1} / λ_K``,
  with k-means seeded 0 like the other state-count variants;
* ``chain_corrected_eigengap``: the library's number of states since 2026-12-21, recomputed here with
  k-means seeded 0 (``current`` uses the fit's own seed) and at most ten states (the library's cap until
  2026-12-24, when it began to search every number the graph can hold; the other spectrum-based
  variants, which read ``_spectrum``, stop at ten too): the relative gap over the one of a drifting trajectory without
  states, whose graph is a chain: ``λ_k ∝ (k − 1)²``, so ``λ_{K+1} / λ_K = (K / (K − 1))²`` (4 at two
  states) with no state in the data (the JSON's ``chain_null_check``: the ratios of a 30-D Brownian
  trajectory's graph, next to the chain's); then the current path;
* ``recursive_chain_split``: the library's states, then each state split again (its own rows' graph)
  while its chain-corrected gap is above 1, i.e. beyond what a drift gives, into that gap's number
  (at most ten states in all); then the current path;
* ``power_law_eigengap``: the relative gap over the one of the spectrum's own power-law trend,
  ``λ_k ∝ (k − 1)^a`` fitted by least squares on ``log λ`` (the chain is ``a = 2``), then the current path;
* ``self_tuning_rotation``: Zelnik-Manor & Perona's (2004) number of states: the ``K`` whose first
  ``K`` eigenvectors are best aligned, after the best rotation, with ``K`` indicator vectors (the
  least cost ``Σ_ij Z_ij² / max_j Z_ij²``, as their quality ``1 − (J / m − 1) / K``), then the current path;
* ``state_count_medoid``: the ``K = 1 .. 10`` whose current path agrees best (symmetric covering,
  summed) with the paths of the other nine: the medoid of the ten segmentations;
* ``states_4``, ``states_10``: four or ten states instead of the library's number, then the current path
  (ten: the most the eigengap may choose; the path and its regimes then decide what is a phase);
* ``edges_scored``: the previous stage with the windows within half a window of either end (which
  read padding) scored like the others, as the library did before 2026-12-20;
* ``suss_window``: DeepSegmenter refitted with the window chosen by SuSS (claspy) instead of
  the red-noise period, then the current path;
* ``absolute_eigengap``: the number of states at the largest absolute gap ``λ_{K+1} − λ_K``
  (von Luxburg's eigengap) instead of the relative one, then the current path;
* ``mdl_state_count``: the number of states ``K = 1 .. 10`` whose minimum-description-length
  path has the least total code length, the states' Gaussian model included (``½ n/τ log det Σ``
  plus ``½ K F log(n / τ)`` for the means: BIC over K);
* ``evidence_state_count``: as ``mdl_state_count``, the means' code length being their marginal
  likelihood under an empirical-Bayes Gaussian prior instead of BIC's ``½ F log(n / τ)`` each (directions
  in which the states do not differ cost nothing);
* ``prediction_strength``: the largest ``K`` whose clustering is reproducible (Tibshirani &
  Walther 2005): the windows split into alternating blocks of one phase's length, each half
  clustered, and a state of one half kept together by the other's clustering (nearest window)
  in at least 80 % of its pairs, both ways on average; then the current path;
* ``kmeans_states_20``, ``kmeans_states_40``: the stage-3 rows cut into 20 or 40 micro-states by k-means
  instead of the eq. (2) clustering, then the current path (its phases, distributions over the states,
  then tell textures apart by finer states; a drift crosses more of them);
* ``micro_states_occupancy``: ten states, then the occupancy code above (a regime is a
  distribution over many small states, as in bag-of-states segmentation);
* ``learned_only``, ``embedding_only``, ``embedding_and_descriptors``: the states clustered
  (the library's number of states) from one block of features instead of the GRU
  states joined with the raw descriptors: the GRU states alone, the autoencoder's embeddings
  alone (averaged over one window, like the GRU states), or the embeddings joined with the raw
  descriptors; then the current path on those features;
* ``regimes_tau_2h``, ``regimes_tau_min_run``, ``regimes_tau_runs``: ``current`` with another ``τ``
  than its ``h / 2``: ``2 h`` (the rows whose windows share samples); one window (``m`` rows); the
  window states' mean run length (every run one draw). The JSON's ``regime_tau_leave_one_suite_out``
  chooses among ``h / 2`` (``current``) and these three for each suite by the mean covering on the
  other suites, and gives the chosen one's covering on the suite left out;
* ``mdl_state_count_pca90``: ``mdl_state_count`` on the features' principal components that explain
  90 % of their variance (on all 68-92 features, the ``K F`` parameters of the means cost more than
  the states explain, so BIC keeps one state);
* ``graph_scan``, ``graph_scan_seeded``: no states at all. The kNN graph of the features (``k = 5``,
  neighbours closer in time than ``τ = 2 h`` windows left out) and Chen & Zhang's (2015) graph-based
  scan: the standardised count of edges crossing each split, against its permutation mean and
  variance. ``graph_scan`` splits by binary segmentation while the best split of a segment clears
  ``α / (n_segment / τ)`` (α = 0.01, one-sided normal); ``graph_scan_seeded`` scans seeded intervals
  (Kovács et al. 2023, decay √2) and keeps the narrowest significant ones first (Baranowski et al.'s
  NOT), Bonferroni over ``Σ n_interval / τ`` positions; ``graph_scan_lag_null`` the seeded scan against
  another null, one that holds for a drifting stroke (whose kNN edges link rows close in time, so that
  every split of it has few crossing edges under the permutation null): edges keep their time lags and
  are placed uniformly in time, so an edge of lag ``d`` crosses split ``t`` of ``n`` rows with probability
  ``min(t, d, n − t, n − d) / (n − d)``; the crossing count is scored against the sum of these (mean) and
  of their binomial variances, edges taken as independent;
* ``states_exclusion_2h``, ``states_exclusion_2h_no_chain``: the states clustered (the library's number)
  on a kNN graph whose rows link no neighbours closer in time than ``2 h`` rows (trivial matches of
  overlapping windows, as a matrix profile's exclusion zone), with and without the links between
  consecutive landmarks; then the current path;
* ``states_local_scaling``: the states clustered (the library's number) on the kNN graph with
  Zelnik-Manor & Perona's (2004) local scaling ``W_ij = exp(−d²_ij / 2 σ_i σ_j)``, ``σ_i`` the distance
  of row ``i`` to its ``k``-th neighbour, instead of one ``σ`` for all rows; then the current path;
* ``states_parallel_analysis``: the number of states from Horn's parallel analysis of the graph's
  Laplacian: the leading eigenvalues (from the second) smaller than in each of 19 phase-randomised
  surrogates of the features (same spectra and cross-spectra, so as smooth in time, but no recurring
  states); then the current path;
* ``feature_period``: the red-noise periodicity test that sets the window, applied once more to the
  window features themselves (rows as time): where they repeat with a period ``p`` of more than one
  window, the motion is made of repeated instances longer than the window (the test picked a
  harmonic), so the features are averaged over ``p`` rows, clustered again, and the current path is
  taken with ``τ = 2 (h + p)`` and every phase at least ``p`` rows (no regimes); elsewhere the current path;
* ``descriptors_one_window``: the raw descriptors' level, slope and spread over one whole window
  (the dominant period: they no longer follow the oscillation's phase) instead of ``2 s`` steps,
  clustered again as the library clusters, then the current path;
* ``descriptors_fundamental``: the stage-3 rows with a third block, the raw descriptors (amplitude
  median, level, slope, spread) over the whole recording's fundamental period (``_whole_fundamental``),
  so that the states see the strongest oscillation and the pattern that repeats; clustered again as
  the library clusters, then the current path (the current path itself where there is no longer
  fundamental than the window);
* ``log_amplitudes``: the stage-3 rows with the raw descriptors' two amplitudes on a log scale above
  each channel's measurement noise (``_log_amplitude_descriptors``), clustered again as the library clusters,
  then the current path; ``log_amplitudes_first_difference`` and ``log_amplitudes_median`` with the
  floor from first differences or at the median amplitude, ``log_amplitudes_centred`` with first
  differences and each recording's median log amplitude subtracted. The library's third block, the
  same two amplitudes over all channels together (``features.log_energy``, in the log's own units: centred,
  divided by the square root of its two columns, not z-scored, so that an energy that only carries noise is
  not magnified to the other blocks' weight), is replaced (``_log_energy_block``, clustered again) in:
  ``without_energy``: no energy block (the library's rows until it adopted the block); ``log_energy``: the block
  z-scored as the other blocks (as it was first tried, 3d6ff35); ``log_energy_nearest``: ``log_energy`` with
  ``nearest_windows``; ``log_energy_median``, ``log_energy_median_units``: the block z-scored or in its own
  units, the spread's norm running-median filtered as the quadrature amplitude is (over ``4 s + 1`` steps: a
  jump's spike in the local statistics is not a phase); ``log_spread``, ``log_spread_median``: ``log_energy``,
  ``log_energy_median`` with the spread's column alone (the quadrature amplitude of a channel that does not
  oscillate is a distance from its median position); ``log_energy_reliable``: ``log_energy`` with each of its
  columns weighted by its reliability, the share of its variance that is not the noise of its estimate,
  ``1 − ½ mean(Δ_h²) / var`` (``Δ_h`` its differences one window, ``h`` rows, apart: two windows that share no
  sample), so that an energy that only carries noise weighs nothing and one that tells phases apart weighs
  as a block; ``all_reliable``: the same, the GRU and raw blocks weighted column by column too;
  ``log_energy_speed``: ``log_energy`` with a third column in its block, the log speed of ``speed_block``;
  ``energy_speed``: the library's block with that third column, in the log's units as the block.
  ``linear_amplitudes``: the amplitudes linear (the library's rows until it adopted the
  first differences' floor), clustered again; ``reclustered``: the library's own rows clustered again the
  same way (the control: the clustering's seed is not the fit's);
* ``no_temporal_edges``: the library's clustering on the kNN graph alone, without the edges
  between consecutive windows (whose chain biases the eigengap towards two states), then the current path;
* ``step_or_ramp_merge``: the current path, then neighbouring runs joined while one straight
  line in time codes their whitened features no worse than a step plus ``β`` (a drift through
  one phase is a line);
* ``recurring_states``: the smallest number of states ``K = 1 .. 10`` whose current path has the
  most states that occur in two runs or more (activities alternate; a drift through one phase
  splits it into states that occur once), then that path;
* ``view_agreement``: the number of states ``K = 2 .. 10`` at which the two views of the
  features, the learned block alone and the raw descriptors alone, each clustered into ``K``
  states and put through the current path, agree best (a state that both views see is real; a
  chain split falls at a different place in each), then the current path at that ``K``;
* ``dominant_window``: DeepSegmenter refitted with the window at the periodicity test's period, the
  strongest oscillation (the library's window until 2026-12-24), instead of the period at which the
  motion repeats where that oscillation dominates (:func:`~segpromp.segmentation.features.fundamental_period`
  on stretches of eight fundamentals, the library's since), then the current path;
* ``fundamental_window``: DeepSegmenter refitted with the window at the recording's fundamental
  period read on the whole recording (``_whole_fundamental``: the multiple of the strongest period
  at which the autocorrelation repeats; a pattern whose strongest harmonic is not its first has its
  spectral peak at a fraction of its period, and features over a shorter window follow its phase),
  then the current path;
* ``epochs_60``: DeepSegmenter refitted with three times the default training (60 epochs),
  then the current path;
* ``seed_medoid``: DeepSegmenter fitted with ``random_state`` 0 to 4, and of the five current
  paths the one that agrees best (symmetric covering, summed) with the others: the consensus;
* ``gaussian_placement``: the current path, then each change point moved, within one window (the
  feature rows' blur: a row reads two windows), to the split of the recording that two Gaussians
  (own mean and covariance each) fit best (``spectral.refine_boundaries(cost="gaussian")``);
* ``line_placement``: the same with two least-squares lines per channel instead;
* ``localisation_bound``: the current path with every change point that lies within one window of
  a true one moved onto it. It reads the truth: what perfect placement of the same change points gives;
* ``true_state_count``: the current path over the clustering into the truth's number of kinds of
  phase (``_true_state_count``, at most ten), i.e. ``n_states`` given by a user who knows it. It reads the truth;
* ``best_state_count``: for each recording, the ``K = 1 .. 10`` whose current path covers the
  truth best. It reads the truth, so it is not a method: it bounds what any choice of the
  number of states can reach with these features and this path (the Markdown adds the covering of each
  suite with one number of states for all its recordings). The JSON's ``state_counts`` lists,
  per suite and recording, the library's number of states next to this best one, and the
  spectrum's ``λ_1 .. λ_3`` that the eigengap read; ``best_state_count_nearest``: the same with the
  nearest windows in the path (``nearest_windows``), the bound of the two together;

* ``soft_counts``: ``current`` with each window counted as its kNN posterior over the states (the
  share of its ``k`` nearest landmarks of the clustering in each) instead of its one state
  (``regime_codes.py``);
* ``markov_regimes``: ``current`` with every phase a first-order Markov chain over the states (one KT
  code per previous state) instead of independent draws (``regime_codes.py``);
* ``subset_regimes``: ``current`` with every phase coded as which states it uses and a KT code over
  those alone, instead of a KT code over all of them (``regime_codes.py``: many states, few in a phase);
* ``nearest_windows_k3``: ``nearest_windows`` with each window's three nearest windows, each a third of
  a draw, every phase its own name (``regime_codes.several_neighbours_path``; ClaSP votes over three);
* ``nearest_subsequences``: ``nearest_windows`` with each window's nearest window found among the raw
  subsequences around the window centres, of the width ClaSP's SuSS chooses, each channel z-normalised
  within its subsequence (ClaSP's distance), the overlapping ones left out; ``nearest_subsequences_recurring``:
  the same neighbours, a neighbour outside its row's phase that shares the row's state coded among that
  state's windows outside the phase (a phase that recurs is not merged with what lies between its
  occurrences), every phase its own name (``regime_codes.recurring_neighbours_path``); ``nearest_windows_recurring``:
  that code with the clustered rows' own nearest windows (``nearest_windows``' neighbours), which mostly share
  their row's state;
* ``neighbour_code``, ``neighbour_code_2h``: ``current`` with a second stream in the same description
  length: every window's nearest window in feature space among those that share no sample with it
  (``h`` rows away or more; ``2 h`` for ``neighbour_code_2h``), coded as inside its phase or not and then
  uniformly over the phase or the rest (``regime_codes.neighbour_regime_path``): ClaSP's self-supervised
  signal, which tells apart phases whose windows visit the same states in the same shares; every phase
  its own name (types of the state counts would pool again the phases that differ only in their neighbours);
* ``nearest_shapes``: ``nearest_windows`` with each window's nearest window found among the windows' own
  shapes instead of the clustered features: the low-pass filtered, resampled window that the autoencoder
  reads (``features.Windows``), less its level and slope, divided by its norm (a z-normalised subsequence,
  as ClaSP and the matrix profile compare them);
* ``robust_background_window``: DeepSegmenter refitted where its window changes when every period must also
  stand out from the median-smoothed spectrum over a twentieth of its bins (Mann & Lees 1996;
  ``period_background.py``), the current path;
* ``with_level``: the stage-3 rows with the local level back in the raw descriptors (the library's rows
  until 2026-12-24; the same rows as ``log_amplitudes_first_difference``), clustered again. The grating demos
  fitted at once are scored with them (``with_level``), with the library's rows without each recording's
  rows centred on their own mean (``not_centred``), and with neither change (``previous``: the library until
  2026-12-24);
* ``speed_block``: the stage-3 rows with another block, the log of the speed over one window (the norm
  over the channels of each one's least-squares change across the window) above what noise alone gives
  (``ν² = Σ_c 12 σ_c² / w``, ``σ_c`` each channel's ``noise_level``), clustered again: whether and how fast the
  motion moves, whichever direction (a reach and a hold differ there, wherever they are);
  ``speed_scales_2``, ``speed_scales_3``: the library's energy block with that log speed over ``w`` and ``4 w``
  (and ``16 w``; each at most half the recording) as more columns, in the log's units as ``energy_speed``: a
  move slower than a window (a reach over many) leaves its noise only over several windows, where an
  oscillation comes back; ``speed_scales_2_edge``, ``speed_scales_3_edge``, ``speed_scales_all_edge`` (every
  ``w 4^k`` up to half the recording): the same with each speed over more than one window read on whichever of
  the windows that end at, are centred on or start at each step fits its line best (Kuwahara's edge-preserving
  choice, ``_edge_log_speed_rows``), so that it does not smear across a change point; ``speed_scales_3_edges``
  the one over one window read so too; ``speed_scales_3_edges_reliable``: that, each speed weighted by its
  ``features.reliability`` (the library's block since 2026-12-24, rebuilt from the fits); ``without_speeds``: the
  library's rows with the log energy alone in their energy block (the library until then; also a floor of
  ``--grating-joint``);
* ``raw_line_test``, ``raw_likelihood_test``: the current path, then every change point kept only where
  splitting the raw (z-scored) recording there is significant at ``0.01 / T``, on the stretch of two
  windows either side: the F-test of one line per channel against two (``spectral.prune_boundaries``),
  or the likelihood ratio of one line and one noise variance per channel against two (χ² with ``3 D + 1``
  degrees of freedom);
* ``fundamental_line_window``: ``fundamental_window`` only where the fundamental's own spectral line
  stands out from red noise (``_whole_fundamental(line_test=True)``), the dominant period elsewhere;
* ``fundamental_stretch4_window``, ``fundamental_stretch16_window``: the library's window with the multiple
  read on stretches of four or sixteen fundamentals instead of eight (how much the length matters);
* ``aligned_windows``: DeepSegmenter refitted with its autoencoder reading each window's Fourier coefficients
  aligned in time by each channel's first harmonic, ``X_k e^{-i k φ_1}``, instead of their magnitudes
  (``_AlignedWindows``: as shift-invariant, but the harmonics' relative phases, the pattern's shape, kept), then
  the current path;
* ``level_free``: DeepSegmenter refitted with no level anywhere (neither the autoencoder's windows'
  mean level nor the raw descriptors' local level and amplitude): a state is a kind of motion
  wherever it happens, then the current path.

``--seeds 0 1 2`` fits every recording once per ``random_state`` (each variant reads the fits of
its own settings at that seed; ``seed_medoid``'s fits fix their own seeds) and reports each
suite's mean covering over the seeds (the change points found and true summed over them), the
per-seed figures (and each recording's covering) in the JSON's ``by_seed``; the leave-one-suite-out choice is made on the means.

Prints one JSON document and a Markdown table (covering, found/true change points per suite). The
JSON's ``leave_one_suite_out`` (and the table's last line) chooses, for each suite left out in turn,
the variant run with the best mean covering on the other suites, among those that do not read the
truth, and gives its covering on the suite left out. ``against_current`` (and the line after it) makes
the same choice between ``current`` and each variant alone: the folds on which the variant is chosen,
and the sum over the suites left out of the coverings that the choice gives, against ``current``'s
(a variant ahead on the suites' sum by one suite's gain is chosen on the other folds, and loses there).
``--grating-joint`` also fits the 12 grating demonstrations at once, at every seed, with the library's rows
and with each amplitude floor among the variants run, and reports the adjusted Rand index of the phase
types against the true phases (issue 14: at least 0.7), the mean covering and the number of states (the median
of what the eigengap finds on each demo's own rows; the JSON lists each demo's), the adjusted Rand index with
``n_states=3`` (the true number of phases) given, and with the number of states from the eigengap of all
the demos' rows together (the library's rule until 529c35d) or the most of the demos' own numbers (its rule
from 529c35d until the energy block) (``_JointCount``).
``--cache DIR`` keeps every recording's fits there (``.npz``, one folder per version of the segmentation code) and reads them back on the next run,
so that a new variant is scored in seconds; ``--variants`` scores only the ones named, ``--suites``
only on the suites named.

Usage: ``python benchmarks/segmentation_boundaries.py [--quick] [--cache DIR] [--seeds 0 1 2] [--variants ...] [--suites ...] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.stats import chi2

import segpromp as sp
from _common import emit, emit_table
from segmentation import SUITES, load_suite
import regime_codes
import state_path
from segpromp.segmentation import boundaries
from segpromp.segmentation.deep.states import _eigengap_scores, cluster_states
from segpromp.segmentation.features import dominant_period, fundamental_period, reliability, speed_lengths, standardised_block
from segpromp.segmentation.metrics import adjusted_rand, covering
from segpromp.segmentation.spectral import spectral_state_labels

VARIANTS = ("current", "path_only", "relative_eigengap", "chain_corrected_eigengap", "recursive_chain_split", "power_law_eigengap", "self_tuning_rotation", "state_count_medoid", "penalty_x3", "free_means_chi2", "occupancy", "states_4", "states_10", "edges_scored", "suss_window",
            "absolute_eigengap", "mdl_state_count", "evidence_state_count", "prediction_strength", "micro_states_occupancy", "kmeans_states_20", "kmeans_states_40",
            "learned_only", "embedding_only", "embedding_and_descriptors", "regimes_tau_2h",
            "regimes_tau_min_run", "regimes_tau_runs", "mdl_state_count_pca90", "graph_scan", "graph_scan_seeded", "graph_scan_lag_null", "states_exclusion_2h", "states_exclusion_2h_no_chain", "states_local_scaling", "states_parallel_analysis",
            "feature_period", "descriptors_one_window", "descriptors_fundamental", "log_amplitudes", "log_amplitudes_first_difference", "log_amplitudes_median", "log_amplitudes_centred", "linear_amplitudes", "log_energy", "log_energy_speed", "log_energy_nearest", "log_energy_median", "log_energy_median_units", "without_energy", "log_spread", "log_spread_median", "log_energy_reliable", "all_reliable", "energy_speed", "speed_scales_2", "speed_scales_3", "speed_scales_2_edge", "speed_scales_3_edge", "speed_scales_3_edges", "speed_scales_3_edges_reliable", "speed_scales_all_edge", "without_speeds", "with_level", "robust_background_window", "reclustered", "no_temporal_edges", "step_or_ramp_merge", "recurring_states", "view_agreement",
            "dominant_window", "fundamental_window", "fundamental_stretch4_window", "fundamental_stretch16_window", "fundamental_line_window", "level_free", "aligned_windows", "soft_counts", "markov_regimes", "subset_regimes", "neighbour_code", "neighbour_code_2h", "nearest_windows", "nearest_windows_k3", "nearest_shapes", "nearest_subsequences", "nearest_subsequences_recurring", "nearest_windows_recurring", "speed_block", "raw_line_test", "raw_likelihood_test",
            "epochs_60", "regime_mixture", "majority_named", "previous_stage", "seed_medoid", "gaussian_placement", "line_placement", "localisation_bound", "true_state_count", "best_state_count", "best_state_count_nearest")
STATE_COUNTS = range(1, 11)


class _Recording(sp.DeepSegmenter):
    """DeepSegmenter that keeps the rows its clustering reads (``state_features_``)."""

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        self.state_features_ = super()._state_features(scaled, hidden)
        return self.state_features_

    def _energy_width(self, scaled) -> int:  # type: ignore[no-untyped-def]
        """Columns of the library's energy block: the log energy's, then the speeds' (``features.log_speeds``)."""
        return ENERGY_COLUMNS + len(speed_lengths(self.window_, min(x.shape[0] for x in scaled)))


class _WithoutSpeeds(_Recording):
    """``_Recording`` whose energy block is the log energy alone, without the speeds (the library until 2026-12-24)."""

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        rows = super()._state_features(scaled, hidden)
        energy = np.concatenate([e[:: self.stride_] for e in _library_log_energy(scaled, self.stride_)])
        self.state_features_ = np.concatenate([rows[:, : -self._energy_width(scaled)], (energy - energy.mean(axis=0)) / math.sqrt(ENERGY_COLUMNS)], axis=1)
        return self.state_features_


class _LevelFreeWindows:
    """A recording's autoencoder windows without their mean level (the first ``D`` columns)."""

    def __init__(self, windows: Any) -> None:
        self.windows, self.n_channels = windows, windows.smooth.shape[1]

    def __len__(self) -> int:
        return len(self.windows)

    def get(self, rows: np.ndarray) -> np.ndarray:
        return self.windows.get(rows)[:, self.n_channels :]


class _LevelFree(_Recording):
    """``_Recording`` with no level anywhere: the windows without their mean, the raw descriptors
    without local level and amplitude (slope and spread over ``2 s`` steps only)."""

    def _windows(self, scaled, p):  # type: ignore[no-untyped-def]
        return [_LevelFreeWindows(w) for w in super()._windows(scaled, p)]

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        from segpromp.segmentation.features import window_features

        learned = standardised_block(np.concatenate([uniform_filter1d(h, size=self._horizon(), axis=0, mode="nearest") for h in hidden]))
        d, w0 = scaled[0].shape[1], max(2, self.stride_)
        raw = standardised_block(np.concatenate([window_features(x, [2 * w0])[:: self.stride_, d:] for x in scaled]))
        self.state_features_ = np.concatenate([learned, raw], axis=1)
        return self.state_features_


class _AlignedWindows:
    """A recording's autoencoder windows with the spectrum's phases kept, aligned in time by each channel's
    first harmonic: the coefficients ``X_k e^{-i k φ_1}`` (real and imaginary parts) in place of ``|X_k|``.
    Like the magnitudes they do not depend on where in its cycle a window of one period starts; unlike them
    they keep the harmonics' relative phases, i.e. the shape of the pattern."""

    def __init__(self, windows: Any) -> None:
        self.windows = windows

    def __len__(self) -> int:
        return len(self.windows)

    def get(self, rows: np.ndarray) -> np.ndarray:
        level, slope, detr = self.windows.parts(rows)
        spectrum = np.fft.rfft(detr, axis=1)[:, 1:] / detr.shape[1]
        harmonic = np.arange(1, spectrum.shape[1] + 1)[None, :, None]
        aligned = spectrum * np.exp(-1j * harmonic * np.angle(spectrum[:, :1, :]))
        n = len(rows)
        return np.concatenate([level, slope, aligned.real.reshape(n, -1), aligned.imag[:, 1:].reshape(n, -1)], axis=1).astype(np.float32)


class _Aligned(_Recording):
    """``_Recording`` whose autoencoder reads ``_AlignedWindows``."""

    def _windows(self, scaled, p):  # type: ignore[no-untyped-def]
        return [_AlignedWindows(w) for w in super()._windows(scaled, p)]


def _fit(args: tuple[np.ndarray, dict[str, Any]]) -> dict[str, Any]:
    x, settings = args
    settings = dict(settings)
    model = _LevelFree if settings.pop("level_free", False) else _Aligned if settings.pop("aligned", False) else _Recording
    seg = model(**{"verbose": False, **settings}).fit(x)
    return {"features": seg.state_features_, "labels": seg.window_states_, "window": seg.window_, "stride": seg.stride_, "horizon": seg._horizon(),
            "n_learned": seg.hidden_states_.shape[1], "n_energy": seg._energy_width([x.reshape(len(x), -1)]),
            "embedding": standardised_block(uniform_filter1d(seg.embedding_, size=seg._horizon(), axis=0, mode="nearest"))}


def _code_version() -> str:
    """A digest of the segmentation package's source: fits cached by other code are not read back."""
    import hashlib

    package = Path(sp.__file__).resolve().parent / "segmentation"
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.read_bytes())
    return digest.hexdigest()[:12]


def _cached_fits(items: list[tuple[str, str, np.ndarray, np.ndarray]], cache: Path | None, setting: str, seed: int = 0) -> list[dict[str, Any]]:
    """Every recording's fit with the DeepSegmenter arguments of ``FIT_SETTINGS[setting]`` at ``random_state=seed``
    (unless the setting fixes its own), from ``cache`` where it has it; new fits are stored there. A recording
    whose setting asks for nothing but the defaults (every argument None) shares the default fit.

    The cache keeps one folder per version of the segmentation code (:func:`_code_version`).
    """
    cache = None if cache is None else cache / _code_version()
    arguments = [{k: v for k, v in FIT_SETTINGS[setting](x).items() if v is not None} for _, _, x, _ in items]
    tags = [setting if given else "default" for given in arguments]
    tags = [tag if seed == 0 else f"{tag}-rs{seed}" for tag in tags]
    paths = [None if cache is None else cache / f"{suite}-{name}-{tag}.npz" for (suite, name, _, _), tag in zip(items, tags)]
    todo = [i for i, path in enumerate(paths) if path is None or not path.exists()]
    fits: dict[int, dict[str, Any]] = {}
    with ProcessPoolExecutor(2) as pool:
        for i, f in zip(todo, pool.map(_fit, [(items[i][2], {"random_state": seed, **arguments[i]}) for i in todo])):
            fits[i] = f
            if paths[i] is not None:
                paths[i].parent.mkdir(parents=True, exist_ok=True)
                np.savez(paths[i], **f)
    for i, path in enumerate(paths):
        if i not in fits:
            with np.load(path) as stored:
                fits[i] = {k: stored[k] if stored[k].ndim else stored[k].item() for k in stored.files}
    return [fits[i] for i in range(len(items))]


def _suss(x: np.ndarray) -> int:
    from claspy.window_size import suss

    z = (x - x.mean(axis=0)) / np.where(x.std(axis=0) > 0, x.std(axis=0), 1.0)
    window = int(np.median([suss(z[:, j].copy()) for j in range(z.shape[1]) if np.ptp(z[:, j]) > 0]))
    return max(8, min(window, x.shape[0] // 2))


def _period_window(x: np.ndarray, period_of: Any) -> int | None:
    """DeepSegmenter's window with its period from ``period_of(z)`` (``z``: the recording z-scored; None: no
    period, the shortest window) instead of the library's, :func:`~segpromp.segmentation.features.fundamental_period`
    on stretches of eight fundamentals; None where the two windows are the same, so that such a recording
    shares the default fit."""
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.features import MIN_WINDOW

    z = _z_scored([np.asarray(x, dtype=np.float64).reshape(len(x), -1)])[0]

    def window(period: float | None) -> int:
        return min(MIN_WINDOW if period is None else max(MIN_WINDOW, int(round(period))), len(z) // 2)

    own = window(period_of(z))
    return None if own == window(fundamental_period([z])) else own


def _robust_background_window(x: np.ndarray) -> int | None:
    """DeepSegmenter's window with every period also standing out from the median-smoothed spectrum over a
    twentieth of its bins (Mann & Lees 1996; ``period_background.py``, ``--bands 0``); None where it is the
    library's, so that such a recording shares the default fit."""
    from unittest import mock

    import period_background
    from segpromp.segmentation import features

    recording = [np.asarray(x, dtype=np.float64).reshape(len(x), -1)]
    with mock.patch.object(features, "_red_noise_period", period_background._robust_period(0)):
        own = period_background.window(recording)
    return None if own == period_background.window(recording) else own


def _whole_fundamental(z: np.ndarray, line_test: bool = False) -> float | None:
    """The period at which the whole recording repeats (``fundamental_period(stretch=None)``); ``line_test``:
    only where the fundamental's own spectral line stands out from red noise (``features._red_noise_ratio``,
    level 0.01 over the ten multiples tried), the dominant period elsewhere: a recording that repeats every
    ``k P`` has a line there, while a mixture of activities of different periods, whose autocorrelation
    peaks at a common multiple of them, has none."""
    from scipy.stats import chi2

    from segpromp.segmentation.features import _red_noise_ratio

    fundamental = fundamental_period([z], stretch=None)
    if line_test and fundamental is not None:
        test = _red_noise_ratio(z)
        line = int(np.argmin(np.abs(test.freqs - 1.0 / fundamental)))
        if test.ratio[line] <= chi2.isf(0.01 / 10, test.dof) / test.dof:
            return dominant_period([z])
    return fundamental


#: the variants of ``_log_amplitude_descriptors`` and their floor
LOG_AMPLITUDES = {"log_amplitudes": "second_difference", "log_amplitudes_first_difference": "first_difference",
                  "log_amplitudes_median": "median", "log_amplitudes_centred": "first_difference_centred",
                  "linear_amplitudes": "linear", "reclustered": "first_difference"}

#: DeepSegmenter arguments (beyond ``random_state`` and ``verbose=False``) of each cached fit, from the
#: recording (``level_free``: the ``_LevelFree`` model)
FIT_SETTINGS = {
    "default": lambda x: {},
    "suss": lambda x: {"window": _suss(x)},
    "dominant": lambda x: {"window": _period_window(x, lambda z: dominant_period([z]))},
    "fundamental": lambda x: {"window": _period_window(x, _whole_fundamental)},
    "fundamental_line": lambda x: {"window": _period_window(x, functools.partial(_whole_fundamental, line_test=True))},
    **{f"fundamental_stretch{m}": (lambda x, m=m: {"window": _period_window(x, lambda z: fundamental_period([z], stretch=m))}) for m in (4, 16)},
    "level_free": lambda x: {"level_free": True},
    "aligned": lambda x: {"aligned": True},
    "epochs_60": lambda x: {"epochs": 60},
    "robust_background": lambda x: {"window": _robust_background_window(x)},
    **{f"seed{k}": (lambda x, k=k: {"random_state": k}) for k in range(1, 5)},
}
#: the fits each refitting variant reads (every other variant reads the default fit)
REFITS = {"suss_window": ("suss",), "dominant_window": ("dominant",), "fundamental_window": ("fundamental",), "epochs_60": ("epochs_60",),
          "fundamental_line_window": ("fundamental_line",),
          **{f"fundamental_stretch{m}_window": (f"fundamental_stretch{m}",) for m in (4, 16)},
          "level_free": ("level_free",),
          "aligned_windows": ("aligned",),
          "robust_background_window": ("robust_background",),
          "seed_medoid": ("default", "seed1", "seed2", "seed3", "seed4")}


def _steps(f: dict[str, Any], path: np.ndarray, placement: str | None = None) -> np.ndarray:
    """The change points (steps) of a path over ``f``'s window centres: every step takes the state of its
    nearest window centre, as the library does; ``placement`` (``"gaussian"`` or ``"lines"``) then moves
    each change point within one window to the split of the recording that this model of either side
    fits best (``spectral.refine_boundaries``, each phase kept at least one window long)."""
    n, stride, window = len(f["recording"]), int(f["stride"]), int(f["window"])
    labels = path[np.minimum((np.arange(n) + stride // 2) // stride, path.size - 1)]
    found = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    if placement is None:
        return found
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.spectral import refine_boundaries

    x = np.asarray(f["recording"], dtype=np.float64)
    return refine_boundaries(_z_scored([x.reshape(n, -1)])[0], found, window, min_size=window, cost=placement)


def _min_run(f: dict[str, Any]) -> int:
    """The shortest phase the library allows, in rows: one window."""
    return max(1, math.ceil(f["window"] / f["stride"]))


def _path(f: dict[str, Any], labels: np.ndarray, penalty: float = 1.0, tau: float | None = None, nearest: bool = False) -> np.ndarray:
    """The library's boundary stage over ``labels``: the phases of least description length, named by type
    (``tau``: rows per state draw, the library's ``h / 2`` when None; ``nearest``: with the nearest windows
    of ``f``'s features, as ``DeepSegmenter(nearest_windows=True)``)."""
    tau = 0.5 * f["horizon"] if tau is None else tau
    exclusion = int(f["horizon"])
    neighbours = [boundaries.nearest_rows(f["features"], exclusion)] if nearest else None
    return boundaries.regime_paths([np.asarray(labels, dtype=np.intp)], tau, penalty, _min_run(f), neighbours, exclusion)[0]


def _window_shapes(f: dict[str, Any]) -> np.ndarray:
    """Each window's shape: the autoencoder's resampled window less its level and slope, z-normalised (ClaSP's distance)."""
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.features import Windows

    x = np.asarray(f["recording"], dtype=np.float64)
    windows = Windows(_z_scored([x.reshape(len(x), -1)])[0], int(f["window"]), int(f["stride"]))
    _, _, shape = windows.parts(np.arange(len(windows)))
    shape = shape.reshape(len(windows), -1)
    return shape / np.maximum(np.linalg.norm(shape, axis=1, keepdims=True), 1e-12)


def _subsequences(x: np.ndarray, width: int, centres: np.ndarray) -> np.ndarray:
    """The ``width``-step subsequence around each centre of ``x`` (channels z-scored), each channel z-normalised
    within it (ClaSP's distance): one flattened row per centre."""
    from segpromp.segmentation.deep import _z_scored

    z = _z_scored([x])[0]
    starts = np.clip(centres - width // 2, 0, len(z) - width)
    rows = np.stack([z[a : a + width] for a in starts])
    std = rows.std(axis=1, keepdims=True)
    return ((rows - rows.mean(axis=1, keepdims=True)) / np.where(std > 1e-9, std, 1.0)).reshape(len(starts), -1)


def _nearest_subsequences_path(f: dict[str, Any], recurring: bool = False) -> np.ndarray:
    """``nearest_windows`` with each window's nearest window found among z-normalised raw subsequences of the
    width SuSS chooses (ClaSP's own representation), those overlapping it (within ``max(h, width / s)`` rows) left out
    (``recurring``: with ``regime_codes.recurring_neighbours_path``'s code, every phase its own name)."""
    x = np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)
    stride, horizon = int(f["stride"]), int(f["horizon"])
    width = min(_suss(x), len(x) // 3)
    rows = _subsequences(x, width, np.arange(len(f["labels"])) * stride)
    exclusion = max(horizon, math.ceil(width / stride))
    neighbours = boundaries.nearest_rows(rows, exclusion)
    labels, tau = np.asarray(f["labels"], dtype=np.intp), 0.5 * horizon
    if recurring and neighbours is not None:
        return regime_codes.recurring_neighbours_path(labels, neighbours, tau, _min_run(f), exclusion)
    return boundaries.regime_paths([labels], tau, 1.0, _min_run(f), [neighbours], exclusion)[0]


def _state_path_of(f: dict[str, Any], labels: np.ndarray, scored_ends: bool = False) -> np.ndarray:
    """The previous stage's state path alone, before its regimes (``scored_ends``: the windows at either
    end that read padding scored like the others, instead of alike in every state)."""
    unscored = 0 if scored_ends else math.ceil(f["window"] / (2 * f["stride"]))
    return state_path.segment_states([f["features"]], [labels], 2.0 * f["horizon"], 1.0, _min_run(f), unscored=unscored)[0][0]


def _previous_path(f: dict[str, Any], labels: np.ndarray, scored_ends: bool = False) -> np.ndarray:
    """The library's boundary stage before 2026-12-23: the Gaussian state path, then its majority-named regimes."""
    return state_path.majority_regimes([_state_path_of(f, labels, scored_ends)], 0.5 * f["horizon"])[0]


def _free_means(f: dict[str, Any], alpha: float = 0.01) -> np.ndarray:
    import ruptures as rpt
    from sklearn.covariance import LedoitWolf

    x, h = f["features"].astype(np.float64), f["horizon"]
    n, dims = x.shape
    diff = (x[h:] - x[:-h]) / math.sqrt(2.0)
    cov = LedoitWolf().fit(diff).covariance_
    white = np.linalg.solve(np.linalg.cholesky(cov + 1e-9 * np.trace(cov) / dims * np.eye(dims)), x.T).T
    tau = 2.0 * h
    penalty = 0.5 * chi2.isf(alpha / max(2.0, n / tau), dims)
    bkps = rpt.KernelCPD(kernel="linear", min_size=max(2, h)).fit(white / math.sqrt(2 * tau)).predict(pen=penalty)
    path = np.zeros(n, dtype=np.intp)
    for b in bkps[:-1]:
        path[b:] += 1
    return path


def _occupancy(f: dict[str, Any], tau: float | None = None) -> np.ndarray:
    z = np.asarray(f["labels"])
    n, k = z.size, int(z.max()) + 1
    tau = 0.5 * f["horizon"] if tau is None else tau
    m = _min_run(f)
    counts = np.concatenate([np.zeros((1, k)), np.cumsum(np.eye(k)[z], axis=0)])
    candidates = np.concatenate([[0], np.flatnonzero(z[1:] != z[:-1]) + 1, [n]])
    beta = math.log(max(2.0, n / tau))

    best = np.full(candidates.size, np.inf)
    best[0] = -beta
    previous = np.zeros(candidates.size, dtype=np.intp)
    for j in range(1, candidates.size):
        end, starts = candidates[j], np.arange(j)
        ok = (end - candidates[starts] >= m) & ((candidates[starts] == 0) | (candidates[starts] >= m))
        if j < candidates.size - 1:
            ok &= n - end >= m
        cost = best[starts] + boundaries._kt_code_length((counts[end] - counts[candidates[starts]]) / tau) + beta
        cost[~ok] = np.inf
        previous[j] = int(np.argmin(cost))
        best[j] = cost[previous[j]]
    path, j, label = np.zeros(n, dtype=np.intp), candidates.size - 1, 0
    while j > 0:
        i = previous[j]
        path[candidates[i] : candidates[j]] = label
        label, j = label + 1, i
    return path


def _regime_mixture(f: dict[str, Any], max_iter: int = 20) -> np.ndarray:
    """One description length for states and regimes together: each regime is a distribution over the
    states (Krichevsky–Trofimov code, one draw every ``τ_r = h / 2`` rows), each row's state is free
    (no switch penalty, no shortest run: switching within a regime costs only that regime's entropy),
    its features a Gaussian of that state (``state_path.state_costs``, ``τ = 2 h``), and a regime
    boundary ``log(n / τ_r)``. Minimised alternately from the clustering's labels: the regimes by the
    library's exact search over the states, then every row's state given its regime's plug-in
    distribution, then the states' means; the path named by each regime's most frequent state.
    """
    x, z = f["features"], np.asarray(f["labels"], dtype=np.intp)
    h = float(f["horizon"])
    tau, tau_r = 2.0 * h, 0.5 * h
    k = int(z.max()) + 1
    beta = boundaries.change_point_cost(z.size, tau_r)
    states = z.copy()
    for _ in range(max_iter):
        starts, stops, cumulative = boundaries._regime_bounds(states, k, tau_r, beta)
        costs = state_path.state_costs([x], [states], tau)[0]
        costs = np.pad(costs, ((0, 0), (0, k - costs.shape[1])), constant_values=np.inf)  # states no row holds
        prior = np.empty_like(costs)
        for a, b in zip(starts, stops):
            counts = (cumulative[b] - cumulative[a]) / tau_r
            prior[a:b] = -np.log((counts + 0.5) / (counts.sum() + k / 2.0)) / tau_r
        new = np.argmin(costs + prior, axis=1)
        if np.array_equal(new, states):
            break
        states = new
    return state_path.majority_regimes([states], tau_r)[0]


def _knn_edges(x: np.ndarray, k: int, exclusion: int) -> np.ndarray:
    """Undirected kNN graph ``(M, 2)``, ``i < j``; neighbours within ``exclusion`` rows of each other are left out."""
    from sklearn.neighbors import NearestNeighbors

    n = len(x)
    neighbours = NearestNeighbors(n_neighbors=min(n - 1, k + 2 * exclusion + 1)).fit(x).kneighbors(x, return_distance=False)
    far = np.abs(neighbours - np.arange(n)[:, None]) > exclusion
    rank = np.cumsum(far, axis=1)
    rows, cols = np.nonzero(far & (rank <= k))
    pairs = np.stack([rows, neighbours[rows, cols]], axis=1)
    return np.unique(np.sort(pairs, axis=1), axis=0)


def _crossing_scan(edges: np.ndarray, a: int, b: int, m: int, lag_null: bool = False) -> tuple[int, float] | None:
    """Best split of ``[a, b)`` by Chen & Zhang's standardised crossing count ``(E R − R) / sd R`` (their Lemma 2.1).

    ``lag_null``: ``E R`` and ``sd R`` of edges that keep their time lags and are placed uniformly in time.
    """
    sub = edges[(edges[:, 0] >= a) & (edges[:, 1] < b)] - a
    n, n_edges = b - a, len(sub)
    if n_edges < 2 or n < max(4, 2 * m):
        return None
    delta = np.zeros(n + 1)
    np.add.at(delta, sub[:, 0] + 1, 1.0)
    np.add.at(delta, sub[:, 1] + 1, -1.0)
    crossing = np.cumsum(delta)[:n]  # edges i < t <= j, left part [0, t)
    t = np.arange(n, dtype=np.float64)
    if lag_null:
        lags, counts = np.unique(sub[:, 1] - sub[:, 0], return_counts=True)
        d = lags[None, :].astype(np.float64)
        p = np.clip(np.minimum(np.minimum(t[:, None], d), np.minimum(n - t[:, None], n - d)) / np.maximum(n - d, 1.0), 0.0, 1.0)
        expected, var = p @ counts, (p * (1.0 - p)) @ counts
    else:
        degree = np.bincount(sub.ravel(), minlength=n).astype(np.float64)
        p1 = 2 * t * (n - t) / (n * (n - 1))
        p2 = 4 * t * (t - 1) * (n - t) * (n - t - 1) / (n * (n - 1) * (n - 2) * (n - 3))
        expected = p1 * n_edges
        var = p2 * n_edges + (0.5 * p1 - p2) * np.sum(degree**2) + (p2 - p1**2) * n_edges**2
    z = np.full(n, -np.inf)
    ok = (t >= m) & (t <= n - m) & (var > 0)
    z[ok] = (expected[ok] - crossing[ok]) / np.sqrt(var[ok])
    best = int(np.argmax(z))
    return (a + best, float(z[best])) if np.isfinite(z[best]) else None


def _seeded_intervals(n: int, m: int, decay: float = math.sqrt(2.0)) -> list[tuple[int, int]]:
    intervals, length = {(0, n)}, n / decay
    while length >= 2 * m:
        count = 2 * math.ceil(n / length) - 1
        shift = (n - length) / (count - 1)
        intervals.update((int(round(i * shift)), min(n, int(round(i * shift + length)))) for i in range(count))
        length /= decay
    return sorted(intervals)


def _graph_scan(f: dict[str, Any], seeded: bool, k: int = 5, alpha: float = 0.01, lag_null: bool = False) -> np.ndarray:
    from scipy.stats import norm

    x, h = f["features"], int(f["horizon"])
    n, tau = len(x), 2 * h
    edges = _knn_edges(x, k, tau)
    change_points = []
    if seeded:
        intervals = _seeded_intervals(n, h)
        level = alpha / sum(max(1.0, (b - a) / tau) for a, b in intervals)
        found = [(b - a, r[0], a, b) for a, b in intervals if (r := _crossing_scan(edges, a, b, h, lag_null)) and norm.sf(r[1]) < level]
        for _, t, a, b in sorted(found):  # narrowest first; an interval holding a kept change point is spent
            if not any(a < c < b for c in change_points):
                change_points.append(t)
    else:
        stack = [(0, n)]
        while stack:
            a, b = stack.pop()
            r = _crossing_scan(edges, a, b, h)
            if r and norm.sf(r[1]) < alpha / max(2.0, (b - a) / tau):
                change_points.append(r[0])
                stack += [(a, r[0]), (r[0], b)]
    path = np.zeros(n, dtype=np.intp)
    for c in change_points:
        path[c:] += 1
    return path


def _state_count_path(f: dict[str, Any], n_states: int, nearest: bool = False) -> np.ndarray:
    """The current path (``nearest``: with the nearest windows) over the eq. (2) clustering into ``n_states``
    states (both kept in ``f``: several variants read them)."""
    labels_by_count, cache = f.setdefault("labels_by_count", {}), f.setdefault("path_by_count", {})
    if n_states not in labels_by_count:
        x = f["features"]
        labels_by_count[n_states] = np.zeros(len(x), dtype=np.intp) if n_states == 1 else cluster_states(x, n_states, 0)[0]
    if (n_states, nearest) not in cache:
        cache[n_states, nearest] = _path(f, labels_by_count[n_states], nearest=nearest)
    return cache[n_states, nearest]


def _gaussian_states(f: dict[str, Any], path: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, float]:
    """A state path's code length without its means: the data under the states' Gaussians (one
    pooled covariance) and the change points; also the Cholesky factor of that covariance, the
    states' means (rows of the states used), their effective rows ``n_k / τ``, and ``n / τ``."""
    from sklearn.covariance import LedoitWolf

    x = f["features"].astype(np.float64)
    n = x.shape[0]
    tau = 2.0 * f["horizon"]
    used = np.unique(path)
    means = np.stack([x[path == k].mean(axis=0) for k in used])
    residual = x - means[np.searchsorted(used, path)]
    factor = np.linalg.cholesky(LedoitWolf(assume_centered=True).fit(residual).covariance_)
    n_eff = max(2.0, n / tau)
    switches = int(np.count_nonzero(path[1:] != path[:-1]))
    data = 0.5 * float(np.sum(np.linalg.solve(factor, residual.T) ** 2)) / tau + n_eff * float(np.sum(np.log(np.diag(factor))))
    nu = np.array([np.count_nonzero(path == k) for k in used]) / tau
    return data + state_path.change_point_penalty(n, tau, used.size) * switches, factor, means, nu, n_eff


def _description_length(f: dict[str, Any], path: np.ndarray) -> float:
    """Total code length of a state path: data under the states' Gaussians, change points, the means (BIC)."""
    cost, _, means, _, n_eff = _gaussian_states(f, path)
    return cost + 0.5 * means.size * math.log(n_eff)


def _evidence_length(f: dict[str, Any], path: np.ndarray) -> float:
    """``_description_length`` with the states' means integrated out under an empirical-Bayes Gaussian prior.

    In the coordinates whitened by the pooled within-state covariance, a state's mean is
    ``μ + δ_k``, ``δ_k ~ N(0, B)``, and its sample mean (``ν_k`` independent rows) costs
    ``½ log det(I + ν_k B) + ½ (m_k − μ)ᵀ (B + I / ν_k)⁻¹ (m_k − μ)`` instead of BIC's
    ``½ F log ν``: directions in which the states do not differ (``B = 0`` there) cost nothing.
    ``B`` is the between-state scatter of the means less their sampling noise (type-II
    maximum likelihood, eigenvalue by eigenvalue).
    """
    cost, factor, means, nu, _ = _gaussian_states(f, path)
    if len(means) == 1:
        return cost
    centred = np.linalg.solve(factor, (means - f["features"].astype(np.float64).mean(axis=0)).T).T  # m_k − μ, whitened
    values, vectors = np.linalg.eigh((centred * (nu / nu.sum())[:, None]).T @ centred)
    b = np.maximum(values - np.mean(1.0 / nu), 0.0)
    projected = centred @ vectors
    for k in range(len(means)):
        cost += 0.5 * float(np.sum(np.log1p(nu[k] * b)) + np.sum(projected[k] ** 2 / (b + 1.0 / nu[k])))
    return cost


def _spectrum(f: dict[str, Any], vectors: bool = False) -> np.ndarray:
    """The smallest eigenvalues of the clustering's normalised Laplacian, or their eigenvectors (kept in ``f``)."""
    if "spectrum" not in f:
        # n_states=1: only the spectrum is read, so no k-means runs
        info = spectral_state_labels(f["features"], n_states=1, random_state=0, max_landmarks=800, max_states=10)[1]
        f["spectrum"], f["eigenvectors"] = info["eigenvalues"], info["eigenvectors"]
    return f["eigenvectors"] if vectors else f["spectrum"]


def corrected_gaps(eigenvalues: np.ndarray, exponent: float | None) -> np.ndarray:
    """``(λ_{K+1} / λ_K) ((K − 1) / K)^a`` for ``K = 2, 3, ...``: ``a = 0`` the relative gap, ``a = 2`` the
    chain correction, ``None`` the exponent of a least-squares fit ``log λ_k ≈ c + a log(k − 1)``."""
    if exponent is None:
        lam = np.maximum(eigenvalues, 1e-3)
        exponent = float(np.polyfit(np.log(np.arange(1, lam.size)), np.log(lam[1:]), 1)[0])
    return _eigengap_scores(eigenvalues, exponent)


def _relative_eigengap(f: dict[str, Any], exponent: float | None = 0.0) -> int:
    """The number of states ``K >= 2`` with the largest :func:`corrected_gaps`."""
    return int(np.argmax(corrected_gaps(_spectrum(f), exponent))) + 2


def _chain_null_check(n: int = 3000, dims: int = 30) -> dict[str, list[float]]:
    """The relative gaps ``λ_{K+1} / λ_K`` of a drifting trajectory's graph (Brownian, no state recurs) and of a chain."""
    x = np.cumsum(np.random.default_rng(0).standard_normal((n, dims)), axis=0)
    lam = spectral_state_labels(x, n_states=1, random_state=0, max_landmarks=800, max_states=10)[1]["eigenvalues"]
    k = np.arange(2, lam.size, dtype=np.float64)
    return {"brownian": [round(float(v), 3) for v in lam[2:] / lam[1:-1]], "chain": [round(float(v), 3) for v in (k / (k - 1.0)) ** 2]}


def _recursive_chain_split(f: dict[str, Any], max_states: int = 10) -> np.ndarray:
    """The library's states, each split while its own graph's chain-corrected gap exceeds 1 (at most ``max_states``)."""
    x, labels = f["features"], np.array(f["labels"])
    queue = list(np.unique(labels))
    while queue and labels.max() + 1 < max_states:
        state = queue.pop(0)
        rows = np.flatnonzero(labels == state)
        if rows.size < 2 * _min_run(f):
            continue
        lam = spectral_state_labels(x[rows], n_states=1, random_state=0, max_landmarks=800, max_states=max_states - labels.max())[1]["eigenvalues"]
        score = corrected_gaps(lam, 2.0)
        if score.size == 0 or score.max() <= 1.0:
            continue
        n_split = int(np.argmax(score)) + 2
        split = spectral_state_labels(x[rows], n_states=n_split, random_state=0, max_landmarks=800)[0]
        new = labels.max() + np.arange(1, n_split)
        for j in range(1, n_split):
            labels[rows[split == j]] = new[j - 1]
        queue += [state, *new]
    return labels


def _rotation_cost(theta: np.ndarray, x: np.ndarray, pairs: list[tuple[int, int]]) -> tuple[float, np.ndarray]:
    """Zelnik-Manor & Perona's alignment cost ``Σ_ij Z_ij² / M_i²`` of ``Z = X R(θ)`` (Givens angles ``θ``) and its gradient."""
    c = x.shape[1]
    givens, derivatives = [], []
    for (i, j), t in zip(pairs, theta):
        g, d = np.eye(c), np.zeros((c, c))
        g[[i, j], [i, j]], g[i, j], g[j, i] = math.cos(t), -math.sin(t), math.sin(t)
        d[[i, j], [i, j]], d[i, j], d[j, i] = -math.sin(t), -math.cos(t), math.cos(t)
        givens.append(g)
        derivatives.append(d)
    left, right = [np.eye(c)], [np.eye(c)]
    for g, h in zip(givens, givens[::-1]):
        left.append(left[-1] @ g)
        right.append(h @ right[-1])
    right = right[::-1]
    z = x @ left[-1]
    rows, top = np.arange(len(z)), np.argmax(z**2, axis=1)
    m2 = z[rows, top] ** 2
    gradient = np.empty(len(pairs))
    for k, d in enumerate(derivatives):
        dz = x @ (left[k] @ d @ right[k + 1])
        dm2 = 2.0 * z[rows, top] * dz[rows, top]
        gradient[k] = np.sum(2.0 * z * dz / m2[:, None] - z**2 * (dm2 / m2**2)[:, None])
    return float(np.sum(z**2 / m2[:, None])), gradient


def _self_tuning_count(f: dict[str, Any], restarts: int = 4) -> int:
    """The number of states whose eigenvectors align best with indicator vectors (Zelnik-Manor & Perona 2004)."""
    from itertools import combinations

    from scipy.optimize import minimize

    vectors, quality = _spectrum(f, vectors=True), {}
    for c in range(2, min(11, vectors.shape[1] + 1)):
        x, pairs = vectors[:, :c], list(combinations(range(c), 2))
        starts = [np.zeros(len(pairs))] + [np.random.RandomState(s).uniform(-np.pi, np.pi, len(pairs)) for s in range(1, restarts)]
        cost = min(minimize(_rotation_cost, t0, args=(x, pairs), jac=True, method="L-BFGS-B", options={"maxiter": 300}).fun for t0 in starts)
        quality[c] = 1.0 - (cost / len(x) - 1.0) / c
    return max(quality, key=quality.get)


def _agreement(a: np.ndarray, b: np.ndarray, n: int) -> float:
    """How well two segmentations of ``n`` steps agree: their covering of each other, averaged."""
    return 0.5 * (covering(a, b, n) + covering(b, a, n))


def _medoid_count(f: dict[str, Any], n: int) -> int:
    """The ``K = 1 .. 10`` whose current path agrees best with the other nine (symmetric covering, summed)."""
    steps = [_steps(f, _state_count_path(f, k)) for k in STATE_COUNTS]
    agreement = np.array([[_agreement(a, b, n) for b in steps] for a in steps])
    np.fill_diagonal(agreement, 0.0)
    return STATE_COUNTS[int(np.argmax(agreement.sum(axis=1)))]


def _absolute_eigengap(f: dict[str, Any]) -> int:
    return int(np.argmax(np.diff(_spectrum(f))[1:])) + 2


def _prediction_strength(f: dict[str, Any], n_states: int, threshold: float = 0.8) -> bool:
    from sklearn.neighbors import NearestNeighbors

    x = f["features"]
    block = (np.arange(len(x)) // _min_run(f)) % 2
    halves = [x[block == 0], x[block == 1]]
    labels = [spectral_state_labels(h, n_states=n_states, random_state=0, max_landmarks=400, max_states=10)[0] for h in halves]
    strength = 0.0
    for a, b in ((0, 1), (1, 0)):
        nearest = NearestNeighbors(n_neighbors=1).fit(halves[a]).kneighbors(halves[b], return_distance=False)[:, 0]
        predicted, shares = labels[a][nearest], []
        for state in np.unique(labels[b]):
            counts = np.bincount(predicted[labels[b] == state])
            if counts.sum() >= 2:
                shares.append((counts * (counts - 1)).sum() / (counts.sum() * (counts.sum() - 1)))
        strength += 0.5 * min(shares)
    return strength >= threshold


def _feature_block(f: dict[str, Any], name: str) -> dict[str, Any]:
    """The recording's stage-4 input with other features, clustered as the library clusters its own."""
    learned, descriptors = f["features"][:, : f["n_learned"]], f["features"][:, f["n_learned"] :]
    x = {"learned_only": learned, "embedding_only": f["embedding"], "embedding_and_descriptors": np.hstack([f["embedding"], descriptors])}[name]
    labels, _ = cluster_states(x, None, 0)
    return dict(f, features=x, labels=labels)


def _current_path(f: dict[str, Any]) -> np.ndarray:
    """The library's boundary stage over the clustering's labels (kept in ``f``)."""
    if "current_path" not in f:
        f["current_path"] = _path(f, f["labels"])
    return f["current_path"]


def _clustered_with(f: dict[str, Any], **graph: Any) -> np.ndarray:
    """The library's clustering (and number of states) on a kNN graph built with other ``graph`` settings."""
    return cluster_states(f["features"], None, 0, **graph)[0]


def _parallel_analysis_count(f: dict[str, Any], n_surrogates: int = 19) -> int:
    """States: the leading Laplacian eigenvalues below those of every phase-randomised surrogate.

    Horn's (1965) parallel analysis on the clustering's graph: a surrogate with the features'
    (cross-)spectra and random Fourier phases (Prichard & Theiler 1994) is as smooth in time as
    they are but has no recurring states; eigenvalue ``k`` counts where it is smaller than in
    all ``n_surrogates`` of them (one-sided level ``1 / (n_surrogates + 1)``), from ``k = 2`` on.
    """
    from segpromp.segmentation.spectral import spectral_state_labels

    x = f["features"]
    graph = dict(n_states=1, random_state=0, max_landmarks=800, max_states=10)
    observed = spectral_state_labels(x, **graph)[1]["eigenvalues"]
    rng = np.random.RandomState(0)
    spectrum, mean = np.fft.rfft(x - x.mean(axis=0), axis=0), x.mean(axis=0)
    null = []
    for _ in range(n_surrogates):
        phases = np.exp(2j * np.pi * rng.uniform(size=spectrum.shape[0]))
        phases[0] = 1.0
        surrogate = np.fft.irfft(spectrum * phases[:, None], n=x.shape[0], axis=0) + mean
        null.append(spectral_state_labels(surrogate, **graph)[1]["eigenvalues"])
    below = observed[1:] < np.min(null, axis=0)[1:]
    return min(10, 1 + (int(np.argmin(below)) if not below.all() else below.size))  # at most the eigengap's 10


def _state_path(f: dict[str, Any]) -> np.ndarray:
    """The state path alone over the clustering's labels (kept in ``f``: the regime variants start from it)."""
    if "state_path" not in f:
        f["state_path"] = _state_path_of(f, f["labels"])
    return f["state_path"]


def _feature_period(f: dict[str, Any]) -> np.ndarray:
    x, h = f["features"], int(f["horizon"])
    period = dominant_period([x])
    if period is None or period <= h:
        return _current_path(f)
    p = int(round(period))
    smooth = standardised_block(uniform_filter1d(x, size=p, axis=0, mode="nearest"))
    labels = cluster_states(smooth, None, 0)[0]
    m = max(p, _min_run(f))
    return state_path.segment_states([smooth], [labels], 2.0 * (h + p), 1.0, m)[0][0]


def _descriptors_one_window(f: dict[str, Any]) -> dict[str, Any]:
    """The stage-4 input with the raw descriptors' level, slope and spread over one whole window
    (one period of the dominant oscillation, so that they do not follow its phase) instead of ``2 s`` steps."""
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.features import local_descriptors

    x = np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)
    w0 = max(2, f["stride"])
    raw = local_descriptors(_z_scored([x]), w0, median_sizes=(4 * w0 + 1,), scales=(f["window"],))[0][:: f["stride"]]
    learned = f["features"][:, : f["n_learned"]]
    rows = min(len(raw), len(learned))
    features = np.concatenate([learned[:rows], standardised_block(raw[:rows]), _library_energy(f)[:rows]], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


#: columns of the library's energy block, the last of its stage-3 rows (one median size and one scale)
ENERGY_COLUMNS = 2


def _energy(f: dict[str, Any]) -> np.ndarray:
    """The library's energy block of the stage-3 rows without its speeds: ``features.log_energy`` alone in its own units,
    centred and over ``√2`` (the library's block until it took in ``features.log_speeds``), recomputed."""
    from segpromp.segmentation.deep import _z_scored

    x = _z_scored([np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)])
    energy = _library_log_energy(x, int(f["stride"]))[0][:: int(f["stride"])]
    return (energy - energy.mean(axis=0)) / math.sqrt(ENERGY_COLUMNS)


def _library_log_energy(scaled: list[np.ndarray], stride: int) -> list[np.ndarray]:
    """``features.log_energy`` of each (scaled) recording at DeepSegmenter's descriptor scale, per step."""
    from segpromp.segmentation.deep import descriptor_scale
    from segpromp.segmentation.features import log_energy

    w0 = descriptor_scale(scaled, stride)
    return log_energy(scaled, w0, median_sizes=(4 * w0 + 1,), scales=(2 * w0,))


def _library_energy(f: dict[str, Any]) -> np.ndarray:
    """The library's energy block of the stage-3 rows, as it clustered it: the log energy and the weighted speeds."""
    return f["features"][:, -int(f["n_energy"]) :]


def _without_energy(f: dict[str, Any]) -> np.ndarray:
    """The library's stage-3 rows without their energy block (log energy and speeds): the GRU states and the raw descriptors."""
    return f["features"][:, : -int(f["n_energy"])]


def _log_speed(f: dict[str, Any]) -> np.ndarray:
    """``(n, 1)``: the log speed over one window above the noise's, at every window centre (``speed_block``)."""
    from segpromp.segmentation.deep import _z_scored

    x = _z_scored([np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)])
    return _log_speed_rows(x, int(f["window"]), int(f["stride"]))[0]


def _log_speed_rows(scaled: list[np.ndarray], window: int, stride: int) -> list[np.ndarray]:
    """Each (scaled) recording's log speed over one window, ``(n_i, 1)`` at every window centre: the norm over
    the channels of each one's least-squares change across the window, above what the noise alone gives
    (``ν² = Σ_c 12 σ_c² / w``, ``σ_c`` the channels' ``noise_level`` over all recordings, at least 0.001)."""
    from segpromp.segmentation.features import noise_level, window_features

    d = scaled[0].shape[1]
    floor = max(math.sqrt(float(np.sum(12.0 * noise_level(scaled) ** 2 / window))), 1e-3)
    # slope times w: each channel's change across the window
    return [np.log(np.linalg.norm(window_features(x, [window])[:, d : 2 * d], axis=1) + floor)[::stride, None] for x in scaled]


def _edge_log_speed_rows(scaled: list[np.ndarray], window: int, stride: int) -> list[np.ndarray]:
    """``_log_speed_rows`` read, at every step, on whichever of the windows that end at it, are centred on it or
    start at it fits its line best (``features.log_speeds`` over ``window`` alone), at every window centre."""
    from segpromp.segmentation.features import log_speeds

    return [v[::stride] for v in log_speeds(scaled, window, n_scales=1)]


def _speed_block(f: dict[str, Any]) -> dict[str, Any]:
    """The stage-3 rows with the log speed over one window above the noise's as another block, clustered again."""
    speed = _log_speed(f)
    rows = min(len(speed), len(f["features"]))
    features = np.concatenate([f["features"][:rows], standardised_block(speed[:rows])], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


def _speed_scales(f: dict[str, Any], n_scales: int, edge: bool = False, every_scale: bool = False, reliable: bool = False) -> dict[str, Any]:
    """The stage-3 rows with the log speed of ``_log_speed_rows`` over ``w, 4 w, ...`` (``n_scales`` of them, each at most
    half the recording) as more columns of the energy block, in its log units (``speed_scales_2``, ``speed_scales_3``):
    a slow move (a reach of many windows) leaves its noise only over more than one window, where an oscillation returns.
    With ``edge``, the speeds over more than one window read edge-preserving (``_edge_log_speed_rows``), with
    ``every_scale`` the one over one window too. With ``reliable``, each speed weighted by its ``features.reliability`` one
    of its own lengths apart (two estimates that share no sample), and the block over the root of its columns' squared
    weights: a speed that only carries noise weighs nothing, and the block is the library's."""
    from segpromp.segmentation.deep import _z_scored

    x = _z_scored([np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)])
    window, stride = int(f["window"]), int(f["stride"])
    lengths = speed_lengths(window, x[0].shape[0], n_scales)
    rows_of = _edge_log_speed_rows if edge else _log_speed_rows
    speed = np.concatenate([(rows_of if w > window or every_scale else _log_speed_rows)(x, w, stride)[0] for w in lengths], axis=1)
    rows = min(len(speed), len(f["features"]))
    speed = speed[:rows] - speed[:rows].mean(axis=0)
    columns = ENERGY_COLUMNS + speed.shape[1]
    if reliable:
        weights = reliability([speed], [max(1, round(w / stride)) for w in lengths])
        speed, columns = speed * weights, ENERGY_COLUMNS + float(np.sum(weights**2))
    energy = np.concatenate([_energy(f)[:rows] * math.sqrt(ENERGY_COLUMNS), speed], axis=1) / math.sqrt(columns)
    features = np.concatenate([_without_energy(f)[:rows], energy], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


def _log_amplitude_descriptors(f: dict[str, Any], log: str = "second_difference") -> dict[str, Any]:
    """The stage-3 rows with the raw descriptors, local level included, and their two amplitudes on a log scale
    (``_log_amplitudes``, ``log="first_difference"``: the library's rows until 2026-12-24), or linear
    (``"linear"``), clustered again."""
    from segpromp.segmentation.deep import _z_scored

    x = _z_scored([np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)])
    raw = _library_descriptors(x, f["stride"])
    raw = _log_amplitudes(raw, x, log)[0][:: f["stride"]]
    learned = f["features"][:, : f["n_learned"]]
    rows = min(len(raw), len(learned))
    features = np.concatenate([learned[:rows], standardised_block(raw[:rows]), _library_energy(f)[:rows]], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


def _library_descriptors(scaled: list[np.ndarray], stride: int) -> list[np.ndarray]:
    """DeepSegmenter's raw descriptors of each recording, per step, with the local level (``_state_features``'
    arguments until 2026-12-24; the library's now leave the level out)."""
    from segpromp.segmentation.deep import descriptor_scale
    from segpromp.segmentation.features import local_descriptors

    w0 = descriptor_scale(scaled, stride)
    return local_descriptors(scaled, w0, median_sizes=(4 * w0 + 1,), scales=(2 * w0,))


def _noise_level(scaled: list[np.ndarray], order: int = 1) -> np.ndarray:
    """Each channel's white-noise deviation from its differences of ``order`` 1 or 2, pooled over the
    recordings: ``median|Δx| / (0.6745 √2)`` (the library's ``noise_level``) or ``median|Δ²x| / (0.6745 √6)``."""
    from segpromp.segmentation.features import noise_level

    if order == 1:
        return noise_level(scaled)
    steps = np.concatenate([np.abs(np.diff(x, n=2, axis=0)) for x in scaled])
    return np.median(steps, axis=0) / (0.6745 * math.sqrt(6.0))


def _log_amplitudes(raw: list[np.ndarray], scaled: list[np.ndarray], floor: str) -> list[np.ndarray]:
    """The library's raw descriptors (amplitude median, then level, slope and spread over ``2 s``, per
    recording) with the two amplitudes, the quadrature amplitude and the spread about the local line, as
    ``log(a + ν)``, so that two quiet activities differ by their ratio as two loud ones do. ``ν`` per
    channel, pooled over the recordings, at least 0.001: the measurement noise from second differences,
    ``median|Δ²x| / (0.6745 √6)`` (``"second_difference"``, which a smooth motion's slope does not inflate),
    from first differences, ``median|Δx| / (0.6745 √2)`` (``"first_difference"``), or the median amplitude
    itself (``"median"``); ``"first_difference_centred"``: then each recording's median log amplitude
    subtracted (its overall gain, a session's or a sensor placement's, removed; the same rows as
    ``"first_difference"`` for one recording, whose columns are standardised anyway); ``"linear"``: the
    amplitudes as they are (the library's rows before it took the first differences' floor)."""
    d = scaled[0].shape[1]
    out = [r.copy() for r in raw]
    if floor == "linear":
        return out
    stacked = np.concatenate(raw)
    for block in (slice(0, d), slice(3 * d, 4 * d)):  # amplitude median; spread about the line
        if floor == "median":
            nu = np.median(stacked[:, block], axis=0)
        else:  # first differences for both first_difference floors
            nu = _noise_level(scaled, 2 if floor == "second_difference" else 1)
        for r in out:
            r[:, block] = np.log(r[:, block] + np.maximum(nu, 1e-3))
            if floor == "first_difference_centred":
                r[:, block] -= np.median(r[:, block], axis=0)
    return out


def _log_energy_block(scaled: list[np.ndarray], stride: int, median: bool = False, units: bool = False, spread_only: bool = False) -> np.ndarray:
    """A third block for the stage-3 rows: the motion's two amplitudes over all channels together, the
    quadrature amplitude and the spread about the local line (each the root of the channels' squares), as
    ``log(a + ν)`` with ``ν`` the channels' noise levels (first differences, ``median|Δx| / (0.6745 √2)``,
    root of the squares, at least 0.001): how much the body moves, on a ratio scale, without magnifying a
    channel that only carries noise."""
    from segpromp.segmentation.deep import descriptor_scale
    from segpromp.segmentation.features import amplitude_norms, running_median

    w0 = descriptor_scale(scaled, stride)
    energy = amplitude_norms(scaled, w0, median_sizes=(4 * w0 + 1,), scales=(2 * w0,))  # the library's, before its log
    if median:  # the spread's norm filtered as the amplitude is
        energy = [np.column_stack([e[:, 0], running_median(e[:, 1:], 4 * w0 + 1)[:, 0]]) for e in energy]
    nu = max(float(np.linalg.norm(_noise_level(scaled))), 1e-3)
    energy = np.concatenate([np.log(e + nu)[::stride] for e in energy])
    if spread_only:
        energy = energy[:, 1:]
    if units:  # in the log's own units (one e-fold of energy), centred, not z-scored: noise is not magnified
        return (energy - energy.mean(axis=0)) / math.sqrt(energy.shape[1])
    return standardised_block(energy)


class _SpeedBlock(_Recording):
    """``_Recording`` with the log speed over one window as a fourth block of its rows, z-scored (``speed_block``)."""

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        rows = super()._state_features(scaled, hidden)
        speed = np.concatenate(_log_speed_rows(scaled, self.window_, self.stride_))
        self.state_features_ = np.concatenate([rows, standardised_block(speed)], axis=1)
        return self.state_features_


class _LogEnergy(_Recording):
    """``_Recording`` with its energy block z-scored (``standardised_block``, as the other blocks) instead of in its own units."""

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        rows = super()._state_features(scaled, hidden)
        n = self._energy_width(scaled)
        self.state_features_ = np.concatenate([rows[:, :-n], standardised_block(rows[:, -n:])], axis=1)
        return self.state_features_


def _reliability(x: np.ndarray, lag: int) -> np.ndarray:
    """Each column's share of variance that is not the noise of its estimate (``features.reliability``), every
    column's differences ``lag`` rows apart."""
    from segpromp.segmentation.features import reliability

    return reliability([x], [lag] * x.shape[1])


def _log_energy_descriptors(f: dict[str, Any], speed: bool = False, median: bool = False, units: bool = False, spread_only: bool = False) -> dict[str, Any]:
    """The stage-3 rows with ``_log_energy_block`` in place of the library's energy block (``speed``: with the log speed of
    ``_log_speed`` in it), clustered again."""
    from segpromp.segmentation.deep import _z_scored

    x = _z_scored([np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)])
    energy = _log_energy_block(x, f["stride"], median, units, spread_only)
    if speed:
        rows = min(len(energy), len(f["features"]))
        energy = standardised_block(np.concatenate([energy[:rows], _log_speed(f)[:rows]], axis=1))
    rows = min(len(energy), len(f["features"]))
    features = np.concatenate([_without_energy(f)[:rows], energy[:rows]], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


class _LogAmplitudes(_Recording):
    """``_Recording`` whose raw descriptors have their amplitudes on a log scale (``_log_amplitudes``)."""

    floor = "first_difference"

    def _state_features(self, scaled, hidden):  # type: ignore[no-untyped-def]
        library = super()._state_features(scaled, hidden)
        raw = _log_amplitudes(_library_descriptors(scaled, self.stride_), scaled, self.floor)
        raw = standardised_block(np.concatenate([r[:: self.stride_] for r in raw]))
        self.state_features_ = np.concatenate([library[:, : hidden[0].shape[1]], raw, library[:, -self._energy_width(scaled):]], axis=1)
        return self.state_features_


class _NotCentred(_Recording):
    """``_Recording`` whose recordings fitted together keep their rows as they are, not centred each on its own mean."""

    @staticmethod
    def _centred(features: np.ndarray, splits: np.ndarray) -> np.ndarray:
        return features


class _Previous(_LogAmplitudes, _NotCentred):
    """The library before two of its changes of 2026-12-24: the local level among the raw descriptors, the recordings fitted
    together not centred (with the speeds of its energy block, which came after)."""


class _JointCount:
    """Mixin for a fit of several recordings at once with another number of states than the library's
    (the median of what the eigengap finds on each recording's own rows, rounded up): ``rule="pooled"``,
    the eigengap of all their rows together (the library's rule until 529c35d); ``"most"``, the most of
    the recordings' own numbers (its rule from 529c35d until the energy block)."""

    rule = "pooled"

    def _joint_state_count(self, counts: list[int]) -> int | None:
        return None if self.rule == "pooled" else max(counts)


def grating_joint(seeds: list[int], floors: list[str | None]) -> dict[str, list[dict[str, float]]]:
    """The 12 grating demonstrations fitted at once, per seed, with the library's rows (floor None), with
    log amplitudes over each floor, with the energy block z-scored (``"energy"``), with ``nearest_windows=True`` (``"nearest_windows"``), with both (``"energy_nearest"``) and with the log speed as a fourth block (``"speed_block"``), with the local level back in the raw descriptors (``"with_level"``), without each recording's rows centred on their own mean (``"not_centred"``), and with neither change (``"previous"``): the adjusted Rand index of the phase types against the true phases
    (also with ``n_states=3`` given), the mean covering, the number of states."""
    from segpromp.datasets import real

    data = real.load_grating()
    truth = np.concatenate(data.labels)

    def mean_covering(seg: Any) -> float:
        return float(np.mean([covering(c, cp, d.shape[0]) for c, cp, d in zip(data.change_points, seg.change_points_, data.demos)]))

    out: dict[str, list[dict[str, float]]] = {}
    for floor in floors:
        for seed in seeds:
            model = (_Recording if floor in (None, "nearest_windows") else _LogEnergy if floor in ("energy", "energy_nearest")
                     else _SpeedBlock if floor == "speed_block" else _NotCentred if floor == "not_centred" else _Previous if floor == "previous"
                     else _WithoutSpeeds if floor == "without_speeds"
                     else type("_Floored", (_LogAmplitudes,), {"floor": "first_difference" if floor == "with_level" else floor}))
            extra = {"nearest_windows": True} if floor in ("nearest_windows", "energy_nearest") else {}
            seg = model(random_state=seed, verbose=False, **extra).fit(data.demos)
            three = model(n_states=3, random_state=seed, verbose=False, **extra).fit(data.demos)  # the true number of phases, given
            entry = {"adjusted_rand": float(adjusted_rand(truth, np.concatenate(seg.labels_))),
                     "covering": mean_covering(seg), "n_states": int(seg.n_states_),
                     "adjusted_rand_3_states": float(adjusted_rand(truth, np.concatenate(three.labels_)))}
            entry["recording_n_states"] = [int(k) for k in seg.spectral_info_["recording_n_states"]]
            for rule in ("pooled", "most"):
                other = type("_Counted", (_JointCount, model), {"rule": rule})(random_state=seed, verbose=False, **extra).fit(data.demos)
                entry[f"adjusted_rand_{rule}_count"] = float(adjusted_rand(truth, np.concatenate(other.labels_)))
                entry[f"covering_{rule}_count"] = mean_covering(other)
                entry[f"n_states_{rule}_count"] = int(other.n_states_)
            out.setdefault(floor or "library", []).append(entry)
            print(f"[boundaries bench] grating joint, {floor or 'library'}, random_state={seed}: {out[floor or 'library'][-1]}", file=sys.stderr)
    return out


def _descriptors_fundamental(f: dict[str, Any]) -> dict[str, Any]:
    """The stage-3 rows with a third block: the raw descriptors over the recording's fundamental period
    read on the whole recording (``_whole_fundamental``), so that the states see both time scales; clustered again as
    the library clusters."""
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.features import local_descriptors

    x = np.asarray(f["recording"], dtype=np.float64).reshape(len(f["recording"]), -1)
    fundamental = _period_window(x, _whole_fundamental)
    if fundamental is None or fundamental <= f["window"]:
        return f
    w0 = max(2, f["stride"])
    slow = local_descriptors(_z_scored([x]), w0, median_sizes=(fundamental,), scales=(fundamental,))[0][:: f["stride"]]
    rows = min(len(slow), len(f["features"]))
    features = np.concatenate([f["features"][:rows], standardised_block(slow[:rows])], axis=1)
    return dict(f, features=features, labels=cluster_states(features, None, 0)[0])


def _step_or_ramp(f: dict[str, Any], path: np.ndarray) -> np.ndarray:
    """``path`` with two neighbouring runs joined while one straight line in time codes their features
    no worse than the two runs' means plus the change point.

    Both models have two parameters per feature (two means; a level and a slope), so the
    comparison is of their residuals alone, in the coordinates whitened by the pooled
    within-state covariance, ``½ (RSS_line − RSS_step) / τ`` against ``β``: a drift through one
    phase (a chain split) is a line, a change of phase is a step. The weakest change point is
    joined first, then the test is repeated.
    """
    x = f["features"].astype(np.float64)
    n, tau = x.shape[0], 2.0 * f["horizon"]
    _, factor, means, _, _ = _gaussian_states(f, path)
    white = np.linalg.solve(factor, x.T).T
    beta = state_path.change_point_penalty(n, tau, len(means))
    edges = [0, *(np.flatnonzero(path[1:] != path[:-1]) + 1).tolist(), n]

    def gain(a: int, b: int, c: int) -> float:
        step = sum(float(np.sum((white[i:j] - white[i:j].mean(axis=0)) ** 2)) for i, j in ((a, b), (b, c)))
        design = np.c_[np.ones(c - a), np.arange(c - a) - (c - a - 1) / 2.0]
        line = float(np.sum((white[a:c] - design @ np.linalg.lstsq(design, white[a:c], rcond=None)[0]) ** 2))
        return 0.5 * (line - step) / tau

    while len(edges) > 2:
        gains = [gain(edges[i - 1], edges[i], edges[i + 1]) for i in range(1, len(edges) - 1)]
        weakest = int(np.argmin(gains))
        if gains[weakest] > beta:
            break
        del edges[weakest + 1]
    joined = np.zeros(n, dtype=np.intp)
    for run, start in enumerate(edges[1:-1], start=1):
        joined[start:] = run
    return joined


def _recurring_states(path: np.ndarray) -> int:
    """How many states of ``path`` occur in two runs or more."""
    starts = np.r_[0, np.flatnonzero(path[1:] != path[:-1]) + 1]
    return int(np.count_nonzero(np.bincount(path[starts]) >= 2))


def _view_agreement_count(f: dict[str, Any], n: int) -> int:
    """The ``K = 2 .. 10`` at which the learned block alone and the raw descriptors alone, each clustered into
    ``K`` states and put through the current path, agree best (symmetric covering of their change points)."""
    views = (f["features"][:, : f["n_learned"]], f["features"][:, f["n_learned"] :])
    counts = [k for k in STATE_COUNTS if k > 1]
    found = [[_steps(f, _path(dict(f, features=v), cluster_states(v, k, 0)[0])) for k in counts] for v in views]
    agreement = [_agreement(a, b, n) for a, b in zip(*found)]
    return counts[int(np.argmax(agreement))]


def _soft_counts(f: dict[str, Any]) -> np.ndarray:
    """Each window's kNN posterior over the clustering's states: the share of its ``k`` nearest landmarks
    (the clustering's own landmarks and ``k``) in each state."""
    from sklearn.neighbors import NearestNeighbors

    from segpromp.segmentation.deep.states import _LANDMARKS
    from segpromp.segmentation.spectral import _default_neighbours, _landmarks

    x, z = f["features"], np.asarray(f["labels"], dtype=np.intp)
    landmarks = _landmarks(len(x), _LANDMARKS)
    k = min(_default_neighbours(landmarks.size), landmarks.size - 1)
    nearest = NearestNeighbors(n_neighbors=k).fit(x[landmarks]).kneighbors(x, return_distance=False)
    return np.eye(int(z.max()) + 1)[z[landmarks][nearest]].mean(axis=1)


def _likelihood_test(x: np.ndarray, change_points: np.ndarray, radius: int, alpha: float = 0.01) -> np.ndarray:
    """The change points where one line and one noise variance per channel on either side beat one for
    both, by the likelihood ratio (χ², ``3 D + 1`` degrees of freedom counting the location) at ``alpha / T``,
    on the stretch of ``2 radius`` steps either side (bounded by the last kept and the next change point)."""
    from segpromp.segmentation.spectral import _line_residuals, _prefix_sums

    n, d = x.shape
    prefix = _prefix_sums(x)

    def fitted(lo: int, hi: int) -> float:  # -max log-likelihood, up to constants
        size = hi - lo
        return 0.5 * size * float(np.sum(np.log(np.maximum(_line_residuals(prefix, lo, hi), 1e-12 * size) / size)))

    threshold, kept = chi2.isf(alpha / n, 3 * d + 1), []
    for i, c in enumerate(int(c) for c in change_points):
        lo = max(kept[-1] if kept else 0, c - 2 * radius)
        hi = min(int(change_points[i + 1]) if i + 1 < len(change_points) else n, c + 2 * radius)
        # kept where a side is too short to test
        if min(c - lo, hi - c) < 4 or 2.0 * (fitted(lo, hi) - fitted(lo, c) - fitted(c, hi)) > threshold:
            kept.append(c)
    return np.asarray(kept, dtype=np.intp)


def _raw_tested(f: dict[str, Any], test: str) -> np.ndarray:
    """The current path's change points kept where the raw recording's split there is significant."""
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.spectral import prune_boundaries

    x = np.asarray(f["recording"], dtype=np.float64)
    z = _z_scored([x.reshape(len(x), -1)])[0]
    found = _steps(f, _current_path(f))
    if test == "lines":
        return prune_boundaries(z, found, int(f["window"]), 0.01)
    return _likelihood_test(z, found, int(f["window"]))


def _variant(name: str, f: dict[str, Any], n: int) -> np.ndarray:
    if name in ("current", "robust_background_window", "suss_window", "dominant_window", "fundamental_window", "fundamental_line_window", "fundamental_stretch4_window", "fundamental_stretch16_window", "level_free", "aligned_windows", "epochs_60"):
        return _current_path(f)
    if name == "soft_counts":
        return regime_codes.regime_path(f["labels"], 0.5 * f["horizon"], _min_run(f), "soft", _soft_counts(f))
    if name == "nearest_windows":
        return _path(f, f["labels"], nearest=True)
    if name == "nearest_shapes":
        return _path(dict(f, features=_window_shapes(f)), f["labels"], nearest=True)
    if name == "nearest_windows_recurring":
        neighbours = boundaries.nearest_rows(f["features"], int(f["horizon"]))
        if neighbours is None:
            return _current_path(f)
        return regime_codes.recurring_neighbours_path(f["labels"], neighbours, 0.5 * f["horizon"], _min_run(f), int(f["horizon"]))
    if name in ("nearest_subsequences", "nearest_subsequences_recurring"):
        return _nearest_subsequences_path(f, recurring=name.endswith("recurring"))
    if name in ("neighbour_code", "neighbour_code_2h"):
        exclusion = _min_run(f) * (2 if name == "neighbour_code_2h" else 1)
        return regime_codes.neighbour_regime_path(f["labels"], f["features"], 0.5 * f["horizon"], _min_run(f), exclusion)
    if name == "markov_regimes":
        return regime_codes.regime_path(f["labels"], 0.5 * f["horizon"], _min_run(f), "markov")
    if name == "subset_regimes":
        return regime_codes.regime_path(f["labels"], 0.5 * f["horizon"], _min_run(f), "subset")
    if name == "nearest_windows_k3":
        return regime_codes.several_neighbours_path(f["labels"], f["features"], 0.5 * f["horizon"], _min_run(f), int(f["horizon"]), 3)
    if name in ("relative_eigengap", "chain_corrected_eigengap", "power_law_eigengap"):
        exponent = {"relative_eigengap": 0.0, "chain_corrected_eigengap": 2.0, "power_law_eigengap": None}[name]
        return _state_count_path(f, _relative_eigengap(f, exponent))
    if name == "recursive_chain_split":
        return _path(f, _recursive_chain_split(f))
    if name == "self_tuning_rotation":
        return _state_count_path(f, _self_tuning_count(f))
    if name == "state_count_medoid":
        return _state_count_path(f, _medoid_count(f, n))
    if name == "path_only":
        return _state_path(f)
    if name == "penalty_x3":
        return _path(f, f["labels"], penalty=3.0)
    if name == "edges_scored":
        return _previous_path(f, f["labels"], scored_ends=True)
    if name == "previous_stage":
        return _previous_path(f, f["labels"])
    if name in ("states_4", "states_10"):
        return _state_count_path(f, int(name.split("_")[1]))
    if name == "free_means_chi2":
        return _free_means(f)
    if name == "occupancy":
        return _occupancy(f)
    if name == "absolute_eigengap":
        return _state_count_path(f, _absolute_eigengap(f))
    if name == "mdl_state_count":
        return min((_state_count_path(f, k) for k in STATE_COUNTS), key=lambda path: _description_length(f, path))
    if name == "evidence_state_count":
        return min((_state_count_path(f, k) for k in STATE_COUNTS), key=lambda path: _evidence_length(f, path))
    if name == "prediction_strength":
        return _state_count_path(f, max([k for k in STATE_COUNTS if k > 1 and _prediction_strength(f, k)], default=1))
    if name in ("learned_only", "embedding_only", "embedding_and_descriptors"):
        g = _feature_block(f, name)
        return _path(g, g["labels"])
    if name == "mdl_state_count_pca90":
        from sklearn.decomposition import PCA

        g = dict(f, features=PCA(n_components=0.9, svd_solver="full").fit_transform(f["features"]))
        g.pop("path_by_count", None)
        return min((_state_count_path(g, k) for k in STATE_COUNTS), key=lambda path: _description_length(g, path))
    if name.startswith("regimes_tau_"):
        z = np.asarray(f["labels"], dtype=np.intp)
        tau = {
            "regimes_tau_2h": 2.0 * f["horizon"],
            "regimes_tau_min_run": float(_min_run(f)),
            "regimes_tau_runs": z.size / (1 + np.count_nonzero(z[1:] != z[:-1])),
        }[name]
        return _path(f, z, tau=tau)
    if name in ("graph_scan", "graph_scan_seeded", "graph_scan_lag_null"):
        return _graph_scan(f, seeded=name != "graph_scan", lag_null=name == "graph_scan_lag_null")
    if name == "feature_period":
        return _feature_period(f)
    if name in ("states_exclusion_2h", "states_exclusion_2h_no_chain"):
        return _path(f, _clustered_with(f, exclusion=int(2 * f["horizon"]), temporal=name == "states_exclusion_2h"))
    if name == "states_parallel_analysis":
        return _state_count_path(f, _parallel_analysis_count(f))
    if name == "recurring_states":
        return _state_count_path(f, min(STATE_COUNTS, key=lambda k: (-_recurring_states(_state_count_path(f, k)), k)))
    if name == "view_agreement":
        return _state_count_path(f, _view_agreement_count(f, n))
    if name == "descriptors_fundamental":
        g = _descriptors_fundamental(f)
        return _path(g, g["labels"]) if g is not f else _current_path(f)
    if name == "speed_block":
        g = _speed_block(f)
        return _path(g, g["labels"])
    if name == "descriptors_one_window":
        g = _descriptors_one_window(f)
        return _path(g, g["labels"])
    if name in LOG_AMPLITUDES or name == "with_level":
        g = _log_amplitude_descriptors(f, LOG_AMPLITUDES.get(name, "first_difference"))
        return _path(g, g["labels"])
    if name in ("log_energy_reliable", "all_reliable"):
        g = _log_energy_descriptors(f)
        h, n_old = int(f["horizon"]), f["features"].shape[1]
        weights = np.sqrt(_reliability(g["features"], h))
        if name == "log_energy_reliable":
            weights[:n_old] = 1.0
        features = g["features"] * weights
        g = dict(g, features=features, labels=cluster_states(features, None, 0)[0])
        return _path(g, g["labels"])
    if name == "without_speeds":
        features = np.concatenate([_without_energy(f), _energy(f)], axis=1)
        g = dict(f, features=features, labels=cluster_states(features, None, 0)[0])
        return _path(g, g["labels"])
    if name.startswith("speed_scales_"):
        count = name.split("_")[2]
        g = _speed_scales(f, 64 if count == "all" else int(count), edge="_edge" in name, every_scale="_edges" in name, reliable=name.endswith("_reliable"))
        return _path(g, g["labels"])
    if name == "energy_speed":
        speed = _log_speed(f)
        rows = min(len(speed), len(f["features"]))
        energy = np.concatenate([_energy(f)[:rows] * math.sqrt(ENERGY_COLUMNS), speed[:rows] - speed[:rows].mean()], axis=1) / math.sqrt(ENERGY_COLUMNS + 1)
        features = np.concatenate([_without_energy(f)[:rows], energy], axis=1)
        g = dict(f, features=features, labels=cluster_states(features, None, 0)[0])
        return _path(g, g["labels"])
    if name == "without_energy":
        features = _without_energy(f)
        g = dict(f, features=features, labels=cluster_states(features, None, 0)[0])
        return _path(g, g["labels"])
    if name in ("log_energy", "log_energy_speed", "log_energy_nearest", "log_energy_median", "log_energy_median_units", "log_spread", "log_spread_median"):
        g = _log_energy_descriptors(f, speed=name == "log_energy_speed", median="median" in name, units=name.endswith("_units"), spread_only=name.startswith("log_spread"))
        return _path(g, g["labels"], nearest=name == "log_energy_nearest")
    if name == "no_temporal_edges":
        return _path(f, _clustered_with(f, temporal=False))
    if name == "step_or_ramp_merge":
        return _step_or_ramp(f, _current_path(f))
    if name == "states_local_scaling":
        return _path(f, _clustered_with(f, sigma="local"))
    if name == "majority_named":
        return state_path.majority_regimes([np.asarray(f["labels"], dtype=np.intp)], 0.5 * f["horizon"])[0]
    if name == "regime_mixture":
        return _regime_mixture(f)
    if name in ("kmeans_states_20", "kmeans_states_40"):
        from sklearn.cluster import MiniBatchKMeans

        k = int(name.rsplit("_", 1)[1])
        return _path(f, MiniBatchKMeans(k, random_state=0, n_init=3, batch_size=2048).fit_predict(f["features"]))
    if name == "micro_states_occupancy":
        return _occupancy(dict(f, labels=cluster_states(f["features"], 10, 0)[0]))
    raise ValueError(name)


def _localisation_bound(f: dict[str, Any], found: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """``found`` with every change point within one window of a true one moved onto it (reads the truth: a bound)."""
    truth, moved = np.asarray(truth), np.asarray(found).copy()
    if truth.size:
        for j, c in enumerate(moved):
            nearest = truth[np.argmin(np.abs(truth - c))]
            if abs(nearest - c) <= f["window"]:
                moved[j] = nearest
    return np.unique(moved)


@functools.cache
def _basicmotions_activity_counts() -> dict[str, int]:
    """Every BasicMotions recording's number of distinct activities, read once."""
    from segpromp.datasets import real

    return {r.name: len(set(r.activities)) for r in real.load_basicmotions()}


def _true_state_count(suite: str, name: str, truth: np.ndarray) -> int:
    """How many kinds of phase the truth of one recording has (at most ten, what the eigengap may choose).

    Paper: one per distinct obstacle factor (overlaps multiply) and the undisturbed sine; grating:
    reach, grate, back; TSSB: every segment its own (its segments come from distinct classes);
    BasicMotions: the distinct activities; synthetic_task: the generator's distinct states that occur;
    reach_hold: two, holds and moves.
    """
    from segmentation import SYNTHETIC, SYNTHETIC_WIDE

    if suite == "paper":
        count = np.unique(sp.datasets.paper_trajectory(random_state=int(name.removeprefix("seed")))[2].labels).size
    elif suite == "grating":
        count = 3
    elif suite == "tssb":
        count = np.size(truth) + 1
    elif suite == "basicmotions":
        count = _basicmotions_activity_counts()[name]
    elif suite == "reach_hold":
        count = 2
    elif suite == "synthetic":
        steps, seed = name.removeprefix("T").split("_seed")
        labels = sp.datasets.synthetic_task(int(steps), dict(SYNTHETIC)[int(steps)], n_dims=7, random_state=int(seed))[1].labels
        count = np.unique(labels).size
    else:  # synthetic_wide: D{channels}_T{steps}_seed{seed}
        dims, seed = name.removeprefix("D").split("_T")[0], name.split("_seed")[1]
        steps, segments, _, states = next(spec for spec in SYNTHETIC_WIDE if spec[2] == int(dims))
        labels = sp.datasets.synthetic_task(steps, segments, n_dims=int(dims), n_states=states, random_state=int(seed))[1].labels
        count = np.unique(labels).size
    return int(min(count, max(STATE_COUNTS)))


def _found(variant: str, fits: list[dict[str, Any]], suite: str, name: str, truth: np.ndarray) -> np.ndarray:
    """The change points (steps) of one recording by ``variant``; ``fits``: the recording's fits that it reads (``REFITS``)."""
    f = fits[0]
    n = len(f["recording"])
    if variant == "seed_medoid":
        candidates = [_steps(g, _current_path(g)) for g in fits]
        return max(candidates, key=lambda c: sum(_agreement(c, other, n) for other in candidates))
    if variant in ("gaussian_placement", "line_placement"):
        return _steps(f, _current_path(f), {"gaussian_placement": "gaussian", "line_placement": "lines"}[variant])
    if variant == "localisation_bound":
        return _localisation_bound(f, _steps(f, _current_path(f)), truth)
    if variant == "true_state_count":
        return _steps(f, _state_count_path(f, _true_state_count(suite, name, truth)))
    if variant in ("raw_line_test", "raw_likelihood_test"):
        return _raw_tested(f, "lines" if variant == "raw_line_test" else "likelihood")
    return _steps(f, _variant(variant, f, n))


REGIME_TAUS = ("current", "regimes_tau_min_run", "regimes_tau_2h", "regimes_tau_runs")
#: the variants that read the truth: bounds, never candidates for a default
READS_TRUTH = ("localisation_bound", "true_state_count", "best_state_count", "best_state_count_nearest")


def _leave_one_suite_out(results: dict[str, Any], candidates: tuple[str, ...]) -> dict[str, Any]:
    """For each suite, the candidate with the best mean covering on the other suites, and its covering there."""
    if not all(c in results for c in candidates):
        return {}
    chosen = {}
    reported = [s for s in SUITES if all(s in results[c] for c in candidates)]
    for left_out in reported:
        others = [s for s in reported if s != left_out]
        best = max(candidates, key=lambda c: np.mean([results[c][s]["covering"] for s in others]))
        chosen[left_out] = {"chosen": best, "covering": results[best][left_out]["covering"]}
    return chosen


def _against_current(results: dict[str, Any]) -> dict[str, Any]:
    """Each variant as the one alternative to ``current``: leave one suite out over the two (the better of them on the
    other suites chosen for the one left out), the folds on which it is chosen and the held-out sum of coverings
    that the choice gives, against ``current``'s sum (the gain a default chosen this way would keep on unseen suites)."""
    out = {}
    for variant in results:
        if variant == "current" or variant in READS_TRUTH:
            continue
        chosen = _leave_one_suite_out(results, ("current", variant))
        if chosen:
            out[variant] = {"folds_chosen": sum(c["chosen"] == variant for c in chosen.values()), "folds": len(chosen),
                            "held_out": float(sum(c["covering"] for c in chosen.values())),
                            "current": float(sum(results["current"][s]["covering"] for s in chosen))}
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a few recordings per suite")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--cache", type=Path, default=None, help="folder that keeps the fits between runs")
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--suites", nargs="+", choices=SUITES, default=list(SUITES), help="the suites to report (default all)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="DeepSegmenter random_state of the fits; each suite's mean over them is reported")
    parser.add_argument("--grating-joint", action="store_true", help="also fit the 12 grating demos at once with each log-amplitude variant run")
    parser.add_argument("--joint-seeds", nargs="+", type=int, default=None, help="random_state of the grating demos fitted at once (default --seeds)")
    args = parser.parse_args(argv)
    suites = [s for s in SUITES if s in args.suites]
    items = [(suite, name, x, truth) for suite in suites for name, x, truth in load_suite(suite, args.quick)]
    settings = sorted({setting for variant in args.variants for setting in REFITS.get(variant, ("default",))})
    # the number of states of the library's clustering against the best one, per recording (first seed)
    state_counts: dict[str, dict[str, list[int]]] = {}
    by_seed: dict[str, dict[str, list[dict[str, float]]]] = {variant: {} for variant in args.variants}
    # every fit first: forking the fitting processes after the variants have started threads can hang them
    fits_by_seed = {}
    for seed in args.seeds:
        print(f"[boundaries bench] fitting DeepSegmenter on {len(items)} recordings ({', '.join(settings)}; random_state={seed})", file=sys.stderr)
        fits_by_seed[seed] = {setting: _cached_fits(items, args.cache, setting, seed) for setting in settings}
    for seed, fits in fits_by_seed.items():
        for variant in args.variants:
            per_suite: dict[str, dict[str, float]] = {}
            for j, (suite, name, x, truth) in enumerate(items):
                read = [fits[setting][j] for setting in REFITS.get(variant, ("default",))]
                for g in read:
                    g["recording"] = x
                f = read[0]
                if variant in ("best_state_count", "best_state_count_nearest"):
                    candidates = [_steps(f, _state_count_path(f, k, nearest=variant.endswith("nearest"))) for k in STATE_COUNTS]
                    coverings = [covering(truth, c, x.shape[0]) for c in candidates]
                    best = int(np.argmax(coverings))
                    found = candidates[best]
                    if seed == args.seeds[0] and variant == "best_state_count":
                        counts = state_counts.setdefault(suite, {"library": [], "best": [], "lambda_1_to_3": [], "covering_by_count": []})
                        counts["covering_by_count"].append([round(float(c), 4) for c in coverings])
                        counts["library"].append(int(np.max(f["labels"])) + 1)
                        counts["best"].append(STATE_COUNTS[best])
                        counts["lambda_1_to_3"].append([round(float(v), 5) for v in _spectrum(f)[1:4]])
                else:
                    found = _found(variant, read, suite, name, truth)
                entry = per_suite.setdefault(suite, {"covering": 0.0, "n": 0, "found": 0, "true": 0, "per_recording": {}})
                score = covering(truth, found, x.shape[0])
                entry["per_recording"][name] = round(score, 4)
                entry["covering"] += score
                entry["n"] += 1
                entry["found"] += int(found.size)
                entry["true"] += int(np.size(truth))
            for s, e in per_suite.items():
                by_seed[variant].setdefault(s, []).append({"covering": e["covering"] / e["n"], "found": e["found"], "true": e["true"], "per_recording": e["per_recording"]})
            print(f"[boundaries bench] {variant} done (random_state={seed})", file=sys.stderr)
    # each suite's mean over the seeds (found / true summed over them)
    results: dict[str, Any] = {
        variant: {s: {"covering": float(np.mean([r["covering"] for r in runs])), "found": sum(r["found"] for r in runs), "true": sum(r["true"] for r in runs)}
                  for s, runs in per_suite.items()}
        for variant, per_suite in by_seed.items()
    }
    chosen = _leave_one_suite_out(results, tuple(v for v in results if v not in READS_TRUTH))
    against = _against_current(results) if "current" in results else {}
    floors = [*dict.fromkeys(LOG_AMPLITUDES[v] for v in args.variants if LOG_AMPLITUDES.get(v, "first_difference") != "first_difference")] + (["energy"] if "log_energy" in args.variants else [])
    floors += ["nearest_windows"] if "nearest_windows" in args.variants else []
    floors += ["energy_nearest"] if "log_energy_nearest" in args.variants else []
    floors += ["speed_block"] if "speed_block" in args.variants else []
    floors += ["without_speeds"] if "without_speeds" in args.variants else []
    floors += ["with_level", "not_centred", "previous"] if "with_level" in args.variants else []
    joint = grating_joint(args.joint_seeds or args.seeds, [None, *floors]) if args.grating_joint else {}
    out = emit({"quick": args.quick, "seeds": args.seeds, "joint_seeds": args.joint_seeds or args.seeds, "variants": results, "by_seed": by_seed, "state_counts": state_counts,
                "regime_tau_leave_one_suite_out": _leave_one_suite_out(results, REGIME_TAUS),
                "leave_one_suite_out": chosen, "against_current": against, "grating_joint": joint,
                "chain_null_check": _chain_null_check()}, args.out)
    table = ["| variant | " + " | ".join(suites) + " |", "|---" * (len(suites) + 1) + "|"]
    for variant, by_suite in results.items():
        table.append(f"| {variant} | " + " | ".join(f"{by_suite[s]['covering']:.3f} ({by_suite[s]['found']}/{by_suite[s]['true']})" for s in suites) + " |")
    if state_counts:  # one number of states for every recording: what each suite would get
        table += ["", "| states | " + " | ".join(suites) + " |", "|---" * (len(suites) + 1) + "|"]
        for j, k in enumerate(STATE_COUNTS):
            table.append(f"| {k} | " + " | ".join(f"{np.mean([c[j] for c in state_counts[s]['covering_by_count']]):.3f}" for s in suites) + " |")
    if len(chosen) > 1:  # each suite left out in turn: the variant best on the others, and its covering there
        table += ["", "Leave one suite out (among the variants run that do not read the truth): "
                  + "; ".join(f"{s} -> {c['chosen']} {c['covering']:.3f}" for s, c in chosen.items())]
    if against:  # each variant as the one alternative to the library's rows
        table += ["", "Each variant alone against current, one suite left out at a time: "
                  + "; ".join(f"{v} chosen on {a['folds_chosen']} of {a['folds']} folds, held out {a['held_out']:.3f} against {a['current']:.3f}" for v, a in against.items())]
    for rows, runs in joint.items():  # the 12 grating demos fitted at once
        table.append(f"Grating demos fitted at once, {rows}: ARI " + " / ".join(f"{r['adjusted_rand']:.3f}" for r in runs)
                     + f" (at least 0.7 at {sum(r['adjusted_rand'] >= 0.7 for r in runs)} of {len(runs)})" + ", covering " + " / ".join(f"{r['covering']:.3f}" for r in runs) + ", states " + " / ".join(str(r["n_states"]) for r in runs)
                     + "; with 3 states given, ARI " + " / ".join(f"{r['adjusted_rand_3_states']:.3f}" for r in runs)
                     + "; states from all rows' eigengap (the previous rule), ARI " + " / ".join(f"{r['adjusted_rand_pooled_count']:.3f}" for r in runs)
                     + " with " + " / ".join(str(r["n_states_pooled_count"]) for r in runs) + " states; with the most of the demos' own numbers, ARI "
                     + " / ".join(f"{r['adjusted_rand_most_count']:.3f}" for r in runs) + " with " + " / ".join(str(r["n_states_most_count"]) for r in runs) + " states")
    emit_table(table, args.out)
    return out


if __name__ == "__main__":
    main()
