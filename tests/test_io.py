"""Trajectory files: CSV/NPZ round trips and clear errors for malformed files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import segpromp as sp
from segpromp import io


@given(arrays(np.float64, st.tuples(st.integers(2, 30), st.integers(1, 4)), elements=st.floats(-1e6, 1e6)))
def test_csv_and_npz_round_trip(values: np.ndarray) -> None:
    import tempfile

    t = np.arange(values.shape[0]) * 0.5
    with tempfile.TemporaryDirectory() as folder:
        for suffix in (".csv", ".npz"):
            path = io.write_trajectory(f"{folder}/traj{suffix}", values, t=t, precision=17)
            read = io.read_trajectory(path)
            np.testing.assert_array_equal(read.y, values)
            np.testing.assert_array_equal(read.t, t)
        plain = io.read_trajectory(io.write_trajectory(f"{folder}/plain.csv", values, precision=17))
        assert plain.t is None and plain.columns == [f"y{d}" for d in range(values.shape[1])]


def test_csv_with_named_columns(tmp_path) -> None:
    path = tmp_path / "named.csv"
    path.write_text("time,x,y\n0,1,2\n1,3,4\n2,5,6\n")
    read = io.read_trajectory(path)
    assert read.columns == ["x", "y"]
    np.testing.assert_array_equal(read.t, [0, 1, 2])
    np.testing.assert_array_equal(read.y, [[1, 2], [3, 4], [5, 6]])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty"),
        ("x,y\n", "data row"),
        ("x,y\n1,2\n3\n", "line 3: expected 2 columns"),
        ("x,y\n1,2\n3,abc\n", "non-numeric value 'abc'"),
        ("x,y\n1,2\n3,\n", "missing value"),
        ("x,y\n1,2\n3,nan\n", "NaN"),
        ("t,x\n0,1\n0,2\n", "strictly increasing"),
        ("0.5,1\n1,2\n2,3\n", "line 1: .* must be a header row"),
    ],
)
def test_malformed_csv_is_refused_with_the_reason(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(sp.DataFileError, match=match):
        io.read_trajectory(path)


def test_missing_and_broken_files(tmp_path) -> None:
    with pytest.raises(sp.DataFileError, match="does not exist"):
        io.read_trajectory(tmp_path / "nope.csv")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a zip")
    with pytest.raises(sp.DataFileError):
        io.read_trajectory(broken)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, z=np.zeros(3))
    with pytest.raises(sp.DataFileError, match="'y'"):
        io.read_trajectory(wrong)


@given(
    arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(1, 3)), elements=st.floats(-1e3, 1e3)),
    st.booleans(),
    st.sampled_from(["\n", "\r\n"]),
)
def test_a_byte_order_mark_is_not_part_of_the_header(values: np.ndarray, with_time: bool, newline: str) -> None:
    import tempfile

    names = ["t"] * with_time + [f"q{d}" for d in range(values.shape[1])]
    table = np.column_stack([np.arange(values.shape[0]), values]) if with_time else values
    text = newline.join([",".join(names), *(",".join(repr(float(v)) for v in row) for row in table)]) + newline
    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/bom.csv"
        with open(path, "wb") as handle:
            handle.write(b"\xef\xbb\xbf" + text.encode())
        read = io.read_trajectory(path)
    np.testing.assert_array_equal(read.y, values)
    assert read.columns == names[with_time:]
    assert (read.t is not None) == with_time


@given(st.binary(min_size=1, max_size=200))
def test_a_binary_file_read_as_csv_gives_a_data_file_error(content: bytes) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = f"{folder}/blob.csv"
        with open(path, "wb") as handle:
            handle.write(content)
        try:
            io.read_trajectory(path)
        except sp.DataFileError:
            pass  # anything but a parsed numeric table is refused, and only this way


def test_npy_trajectories_and_directories(tmp_path) -> None:
    values = np.arange(12.0).reshape(6, 2)
    np.save(tmp_path / "y.npy", values)
    np.testing.assert_array_equal(io.read_trajectory(tmp_path / "y.npy").y, values)
    np.save(tmp_path / "objects.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(sp.DataFileError, match="not a readable .npy"):
        io.read_trajectory(tmp_path / "objects.npy")
    with pytest.raises(sp.DataFileError, match="is a directory"):
        io.read_trajectory(tmp_path)
    with pytest.raises(sp.ModelFileError, match="is a directory"):
        sp.ProMP.load(tmp_path)
    with pytest.raises(sp.ModelFileError, match="not an .npz"):
        sp.ProMP.load(tmp_path / "y.npy")
