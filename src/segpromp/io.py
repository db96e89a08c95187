"""Files: trajectories as CSV or NPZ, and versioned model files.

Model files are ``.npz`` archives of plain numeric arrays plus a JSON header (a format
name, a version, the model class and its hyperparameters). They are always read with
``allow_pickle=False``: loading a file never executes code.

Trajectory CSV files (UTF-8, a byte-order mark allowed) have a header row, an optional
first column ``t`` and one column per dimension. Trajectory NPZ files hold an array ``y``
of shape ``(T, D)`` and optionally ``t`` of shape ``(T,)``; an NPY file holds ``y`` alone.
"""

from __future__ import annotations

import csv
import json
import os
import stat
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import check_times, check_trajectory
from .bags import is_bag, read_bag
from .exceptions import DataFileError, ModelFileError, ValidationError

__all__ = [
    "atomic_path",
    "write_text",
    "Recording",
    "Trajectory",
    "read_bag",
    "read_recording",
    "read_demonstrations",
    "is_bag",
    "read_trajectory",
    "write_trajectory",
    "save_model",
    "load_model",
    "model_class",
    "read_table",
    "MODEL_FORMAT",
    "MODEL_VERSION",
]

MODEL_FORMAT = "segpromp-model"
MODEL_VERSION = 1
_HEADER_KEY = "__segpromp_header__"


@dataclass(frozen=True)
class Recording:
    """A recording read from a file or a ROS bag.

    Attributes
    ----------
    y : ndarray of shape (T, D)
        The values.
    t : ndarray of shape (T,) or None
        Strictly increasing times (seconds for a bag), or None when the file has none.
    columns : list of str
        One name per column (joint names, ``x, y, z, qx, qy, qz, qw``, ...); also ``names``.
    gaps : list of (float, float)
        Intervals between consecutive samples longer than five median steps (bags).
    dropped : int
        Messages dropped because they repeated a time stamp (bags).
    """

    y: np.ndarray
    t: np.ndarray | None
    columns: list[str]
    gaps: list[tuple[float, float]] = field(default_factory=list)
    dropped: int = 0

    @property
    def names(self) -> list[str]:
        return self.columns


#: The name of :class:`Recording` before bags were read (kept for existing code).
Trajectory = Recording


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary file next to ``path`` to write to, which replaces ``path`` only once complete.

    On leaving the block the temporary file is flushed to disk (fsync) and renamed over
    ``path`` (an atomic replacement on POSIX and Windows), so a reader, a crash or a kill
    never finds a truncated or half-replaced file; if the block raises, the temporary file
    is removed and ``path`` is untouched. The temporary name keeps ``path``'s suffix, so
    writers that infer a format from it still work. Every file segpromp writes goes
    through here.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".part{path.suffix}")
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, "rb+") as written:
            os.fsync(written.fileno())
        # mkstemp makes the file private (0600): give it the mode a plain open() would, or keep
        # the mode of the file it replaces
        os.chmod(temporary, stat.S_IMODE(path.stat().st_mode) if path.exists() else 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    if hasattr(os, "O_DIRECTORY"):  # make the rename itself durable
        folder = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`); returns the path."""
    path = Path(path)
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return path


def save_model(path: str | Path, model_class: str, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> Path:
    """Write a model file: ``arrays`` (numeric) and a JSON header with ``model_class`` and ``params``."""
    path = Path(path)
    header = {"format": MODEL_FORMAT, "version": MODEL_VERSION, "class": model_class, "params": params}
    payload = {name: np.asarray(value) for name, value in arrays.items()}
    for name, value in payload.items():
        if value.dtype.kind not in "biuf":
            raise ValidationError(f"model array {name!r} must be numeric, got dtype {value.dtype}")
    try:
        payload[_HEADER_KEY] = np.array(json.dumps(header, default=_json_scalar))
    except TypeError as exc:
        raise ValidationError(f"the hyperparameters of a {model_class} must be plain numbers, strings or None to be saved: {exc}") from None
    with atomic_path(path) as temporary, open(temporary, "wb") as handle:
        np.savez(handle, **payload)
    return path


def _json_scalar(value: Any) -> Any:
    """numpy scalars (``np.int64(8)``, ``np.float32(0.1)``) as the Python numbers they hold."""
    if isinstance(value, np.generic) and value.dtype.kind in "biuf":
        return value.item()
    raise TypeError(f"{value!r} of type {type(value).__name__} is not a number")


def _check_file(path: Path, what: str, error: type[Exception]) -> None:
    if path.is_dir():
        raise error(f"{what} {str(path)!r} is a directory, expected a file")
    if not path.is_file():
        raise error(f"{what} {str(path)!r} does not exist")


def _read_model_archive(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    path = Path(path)
    _check_file(path, "model file", ModelFileError)
    if not zipfile.is_zipfile(path):
        raise ModelFileError(f"{str(path)!r} is not a segpromp model file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            if _HEADER_KEY not in archive.files:
                raise ModelFileError(f"{str(path)!r} is not a segpromp model file (no segpromp header)")
            header = json.loads(str(archive[_HEADER_KEY]))
            arrays = {name: archive[name] for name in archive.files if name != _HEADER_KEY}
    except ModelFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, json.JSONDecodeError, KeyError) as exc:
        raise ModelFileError(f"{str(path)!r} is not a readable segpromp model file: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != MODEL_FORMAT:
        raise ModelFileError(f"{str(path)!r} is not a segpromp model file (header format {header!r:.60})")
    if header.get("version") != MODEL_VERSION:
        raise ModelFileError(
            f"{str(path)!r} has model format version {header.get('version')!r}; this segpromp reads version {MODEL_VERSION}"
        )
    if not isinstance(header.get("params", {}), dict):
        raise ModelFileError(f"{str(path)!r} is a corrupted model file: its params must be a JSON object, got {header['params']!r:.60}")
    return header, arrays


def model_class(path: str | Path) -> str:
    """The model class named in a model file's header (e.g. ``"ProMP"``)."""
    return str(_read_model_archive(path)[0].get("class"))


def load_model(path: str | Path, model_class: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read a model file written by :func:`save_model`; returns ``(params, arrays)``.

    Raises
    ------
    ModelFileError
        If the file is missing, not an ``.npz`` archive, holds pickled data, lacks the
        segpromp header, has an unknown format version, or holds another model class.
    """
    header, arrays = _read_model_archive(path)
    if header.get("class") != model_class:
        raise ModelFileError(f"{str(Path(path))!r} holds a {header.get('class')!r} model, expected {model_class!r}")
    return dict(header.get("params", {})), arrays


def read_recording(path: str | Path, topic: str | None = None, fields: Any = None) -> Recording:
    """A recording from a trajectory file (:func:`read_trajectory`) or from one ``topic`` of a ROS bag (:func:`read_bag`)."""
    if is_bag(path):
        if topic is None:
            raise DataFileError(f"{str(path)!r} is a ROS bag: give the topic to read (--topic)")
        return read_bag(path, topic, fields)
    if topic is not None or fields is not None:
        raise DataFileError(f"a topic and fields apply to ROS bags; {str(path)!r} is not one")
    return read_trajectory(path)


def read_demonstrations(paths: Any, topic: str | None = None, fields: Any = None) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """The demonstrations ``(T_i, D)`` in ``paths`` and their times: every file's own, or None when none has times.

    Files with and without times cannot be mixed (which times would the others get?):
    that raises :class:`~segpromp.exceptions.DataFileError` naming one of each.
    """
    paths = [Path(p) for p in paths]
    recordings = [read_recording(path, topic, fields) for path in paths]
    timed = [r.t is not None for r in recordings]
    if any(timed) and not all(timed):
        with_times = [str(p) for p, has in zip(paths, timed) if has]
        without = [str(p) for p, has in zip(paths, timed) if not has]
        raise DataFileError(
            f"{len(with_times)} demonstration file(s) have a time column ({with_times[0]}, ...) and "
            f"{len(without)} do not ({without[0]}, ...); give every demonstration a time column or none"
        )
    return [r.y for r in recordings], ([r.t for r in recordings] if all(timed) else None)


def read_trajectory(path: str | Path) -> Recording:
    """Read a trajectory from a ``.csv``, ``.npz`` or ``.npy`` file.

    A CSV file needs a header row; a first column named ``t`` (or ``time``) is taken as the
    times. Ragged rows, non-numeric or missing cells and empty files raise
    :class:`~segpromp.exceptions.DataFileError` naming the file and the line.
    """
    path = Path(path)
    if is_bag(path):
        raise DataFileError(f"{str(path)!r} is a ROS bag: read one topic of it with read_bag(path, topic) (--topic)")
    _check_file(path, "trajectory file", DataFileError)
    if path.suffix.lower() in (".npz", ".npy"):
        return _read_numpy(path)
    return _read_csv(path)


def _read_numpy(path: Path) -> Recording:
    """An ``.npy`` array ``y``, or an ``.npz`` archive with ``y`` and optionally ``t`` (never unpickled)."""
    kind = path.suffix.lower()
    try:
        loaded = np.load(path, allow_pickle=False)
        if isinstance(loaded, np.ndarray):
            y, t = loaded, None
        else:
            with loaded as archive:
                if "y" not in archive.files:
                    raise DataFileError(f"{str(path)!r} must hold an array named 'y', found {archive.files}")
                y = archive["y"]
                t = archive["t"] if "t" in archive.files else None
    except DataFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise DataFileError(f"{str(path)!r} is not a readable {kind} trajectory file: {exc}") from exc
    try:
        values = check_trajectory(y, name=f"{path.name}: y")
        times = None if t is None else check_times(t, values.shape[0], name=f"{path.name}: t")
    except ValidationError as exc:
        raise DataFileError(str(exc)) from exc
    return Recording(values, times, [f"y{d}" for d in range(values.shape[1])])


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_table(path: str | Path, min_rows: int = 1) -> tuple[list[str], np.ndarray]:
    """Read a numeric CSV table with a header row; returns the column names and ``(rows, columns)`` values.

    Ragged rows, non-numeric, missing or non-finite cells, a numeric first line (no header:
    reading it as one would silently drop a row of data) and files with fewer than
    ``min_rows`` data rows raise :class:`~segpromp.exceptions.DataFileError` naming the line.
    """
    path = Path(path)
    _check_file(path, "file", DataFileError)
    try:  # utf-8-sig: a byte-order mark (as spreadsheet programs write) is not part of the first name
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = [row for row in csv.reader(handle) if any(cell.strip() for cell in row)]
    except UnicodeDecodeError as exc:
        raise DataFileError(f"{str(path)!r} is not a UTF-8 text (CSV) file: byte {exc.start} is {exc.object[exc.start:exc.start + 1]!r}") from None
    except csv.Error as exc:
        raise DataFileError(f"{str(path)!r} is not a CSV file: {exc}") from None
    if not rows:
        raise DataFileError(f"{str(path)!r} is empty: expected a header row and at least {min_rows} data row(s)")
    header = [cell.strip() for cell in rows[0]]
    if all(_is_number(cell) for cell in header):
        raise DataFileError(
            f"{str(path)!r} line 1: {','.join(header)!r} is numeric, but the first line must be a header row "
            "naming the columns (e.g. t,x,y); add one"
        )
    if len(rows) - 1 < min_rows:
        raise DataFileError(f"{str(path)!r} has {len(rows) - 1} data row(s), at least {min_rows} needed")
    data = np.empty((len(rows) - 1, len(header)))
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise DataFileError(f"{str(path)!r} line {line}: expected {len(header)} columns, got {len(row)}")
        for column, cell in enumerate(row):
            text = cell.strip()
            if not text:
                raise DataFileError(f"{str(path)!r} line {line}: missing value in column {header[column]!r}")
            try:
                data[line - 2, column] = float(text)
            except ValueError:
                raise DataFileError(
                    f"{str(path)!r} line {line}: non-numeric value {text!r} in column {header[column]!r}"
                ) from None
    if not np.all(np.isfinite(data)):
        raise DataFileError(f"{str(path)!r} contains NaN or infinite values")
    return header, data


def _read_csv(path: Path) -> Recording:
    header, data = read_table(path, min_rows=2)
    has_time = header[0].lower() in ("t", "time") and len(header) > 1
    try:
        times = check_times(data[:, 0], data.shape[0], name=f"{path.name}: column t") if has_time else None
    except ValidationError as exc:
        raise DataFileError(str(exc)) from exc
    values = data[:, 1:] if has_time else data
    return Recording(values, times, header[1:] if has_time else header)


def write_trajectory(
    path: str | Path, y: Any, t: Any = None, columns: list[str] | None = None, precision: int = 10
) -> Path:
    """Write a ``(T, D)`` (or ``(T,)``) trajectory, with optional times, as ``.csv`` or ``.npz``."""
    path = Path(path)
    values = check_trajectory(y, "y")
    times = None if t is None else check_times(t, values.shape[0])
    names = columns if columns is not None else [f"y{d}" for d in range(values.shape[1])]
    if len(names) != values.shape[1]:
        raise ValidationError(f"columns must name {values.shape[1]} dimension(s), got {len(names)}")
    with atomic_path(path) as temporary:
        if path.suffix.lower() == ".npz":
            arrays = {"y": values} if times is None else {"y": values, "t": times}
            with open(temporary, "wb") as handle:
                np.savez(handle, **arrays)
        else:
            table = values if times is None else np.column_stack([times, values])
            header = ",".join(names if times is None else ["t", *names])
            np.savetxt(temporary, table, delimiter=",", header=header, comments="", fmt=f"%.{precision}g")
    return path
