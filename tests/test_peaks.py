import numpy as np
import pytest
from scipy.signal import find_peaks
from sklearn.cluster import KMeans
from sklearn.metrics import adjusted_rand_score

import segpromp as sp
from segpromp.exceptions import ValidationError
from segpromp.segmentation import PeakKMeansSegmenter
from segpromp.segmentation.peaks import peak_signal


def test_algorithm_3_against_scipy_and_sklearn():
    _, y, _ = sp.datasets.paper_trajectory(random_state=3)
    seg = PeakKMeansSegmenter(n_clusters=3, random_state=0).fit(y)
    peaks, _ = find_peaks(np.abs(y), height=np.std(y))
    assert np.array_equal(seg.peaks_, peaks)
    reference = KMeans(n_clusters=3, random_state=0).fit_predict(y[peaks].reshape(-1, 1))
    # same partition of the peaks (k-means seeds differ only by label names)
    assert adjusted_rand_score(reference, seg.peak_labels_) > 0.95
    assert seg.n_clusters_ == 3


def test_nearest_peak_rule():
    y = np.zeros(21)
    y[[3, 10, 17]] = [5.0, -5.0, -5.1]
    seg = PeakKMeansSegmenter(n_clusters=2, random_state=0).fit(y)
    assert seg.peaks_.tolist() == [3, 10, 17]
    # peaks 3 | 10,17 in different clusters: boundary midway between 3 and 10 (tie -> earlier)
    assert seg.change_points_.tolist() == [7]
    assert seg.labels_.tolist() == [0] * 7 + [1] * 14


def test_fewer_peaks_than_clusters_and_no_peaks():
    y = np.zeros(30)
    y[10] = 4.0
    seg = PeakKMeansSegmenter(n_clusters=3).fit(y)
    assert seg.n_clusters_ == 1 and seg.change_points_.size == 0
    flat = PeakKMeansSegmenter(n_clusters=3).fit(np.linspace(0, 1, 30))
    assert flat.peaks_.size == 0 and flat.change_points_.size == 0 and flat.n_states_ == 1


def test_multidimensional_abs_is_centred_norm():
    rng = np.random.RandomState(0)
    y = rng.normal(size=(200, 3))
    signal, height = peak_signal(y)
    assert np.allclose(signal, np.linalg.norm(y - y.mean(0), axis=1))
    assert height == pytest.approx(np.sqrt(np.var(y, axis=0).sum()))
    seg = PeakKMeansSegmenter(random_state=1).fit(y)
    assert np.array_equal(seg.peaks_, find_peaks(signal, height=height)[0])
    assert seg.labels_.shape == (200,)


def test_list_of_recordings_shares_clusters():
    _, a, _ = sp.datasets.paper_trajectory(random_state=0)
    _, b, _ = sp.datasets.paper_trajectory(random_state=1)
    seg = PeakKMeansSegmenter(random_state=0).fit([a, b])
    assert seg.n_recordings_ == 2 and len(seg.peaks_) == 2 and len(seg.labels_) == 2
    values = np.concatenate([a[seg.peaks_[0]], b[seg.peaks_[1]]])
    labels = np.concatenate(seg.peak_labels_)
    # each cluster is an interval of peak values, shared by both recordings
    for c in np.unique(labels):
        inside = (values >= values[labels == c].min()) & (values <= values[labels == c].max())
        assert np.all(labels[inside] == c)


def test_determinism():
    _, y, _ = sp.datasets.paper_trajectory(random_state=5)
    a = PeakKMeansSegmenter(random_state=7).fit(y)
    b = PeakKMeansSegmenter(random_state=7).fit(y)
    assert np.array_equal(a.labels_, b.labels_)


@pytest.mark.parametrize("n_clusters", [0, 1.5, "3", True])
def test_bad_n_clusters(n_clusters):
    with pytest.raises(ValidationError, match="n_clusters"):
        PeakKMeansSegmenter(n_clusters=n_clusters).fit(np.sin(np.arange(50.0)))


def test_bad_input():
    with pytest.raises(ValidationError, match="X"):
        PeakKMeansSegmenter().fit([1.0, np.inf, 2.0])
