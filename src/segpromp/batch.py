"""Many recordings at once on Dask: one result file per input, a manifest, resumable after any kill.

:func:`run_batch` sends one task per input to a Dask cluster (an embedded ``LocalCluster``
of single-threaded worker processes, or an existing scheduler), writes every result
atomically into the output folder as it arrives, and appends one line per input to
``manifest.jsonl``: the input's path, its content hash, the status (``done`` or
``failed``), the error message, the seconds it took and the output file. An input that
cannot be read or processed fails alone; every other one is processed.

Re-running the same command skips the inputs whose latest manifest line is ``done`` with
the same content hash and settings and whose output exists. Since an output is renamed
into place before its manifest line is written, a kill at any moment leaves either a
complete output (redone identically, or skipped) or none: a re-run completes the batch
with no duplicate, truncated or lost result, and the manifest is rewritten (atomically)
with exactly one line per input.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._optional import require
from ._progress import progress
from .exceptions import ValidationError
from .io import atomic_path, is_bag, write_text

__all__ = ["expand_inputs", "segment_file", "learn_folder", "learn_skill", "skill_folder", "run_batch", "TASKS"]

MANIFEST = "manifest.jsonl"
_SUFFIXES = (".csv", ".npz", ".npy", ".bag", ".mcap")


def expand_inputs(inputs: Sequence[str | Path], folders: bool = False) -> list[Path]:
    """Files, folders (every trajectory file or bag in them, recursively) and glob patterns, sorted, once each.

    With ``folders`` every input names a folder that is one unit of work (``batch learn``):
    folders and patterns are kept as they are, not opened.
    """
    found: set[Path] = set()
    for item in inputs:
        text = str(item)
        matches = [Path(m) for m in sorted(glob.glob(text, recursive=True))] if glob.has_magic(text) else [Path(text)]
        if not matches:
            raise ValidationError(f"the pattern {text!r} matches no file")
        for path in matches:
            if folders or is_bag(path) or path.is_file():
                found.add(path)
            elif path.is_dir():
                found.update(
                    p for p in path.rglob("*")
                    if not is_bag(p.parent) and ((p.is_file() and p.suffix.lower() in _SUFFIXES) or is_bag(p))
                )
            else:
                found.add(path)  # missing: it fails alone, with its reason
    return sorted(found)


def _content_hash(path: Path) -> str:
    digest = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for file in files:
        digest.update(file.name.encode())
        with open(file, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def segment_file(path: str, settings: dict[str, Any]) -> dict[str, Any]:
    """Segment one recording: what ``segpromp segment`` prints, and the work of one batch task.

    ``settings``: ``method`` (``peaks``, ``spectral`` or ``deep``), ``n_states``, ``seed``,
    ``topic`` and ``fields`` (for bags), ``verbose`` (training progress; default False).
    """
    import numpy as np

    from . import segmentation
    from .io import read_recording

    recording = read_recording(path, settings.get("topic"), settings.get("fields"))
    method, n_states, seed = settings["method"], settings.get("n_states"), settings.get("seed", 0)
    if method == "peaks":
        segmenter = segmentation.PeakKMeansSegmenter(n_clusters=n_states or 3, random_state=seed)
    elif method == "spectral":
        segmenter = segmentation.SpectralSegmenter(n_states=n_states, random_state=seed)
    else:
        segmenter = segmentation.DeepSegmenter(n_states=n_states, random_state=seed, verbose=bool(settings.get("verbose")))
    segmenter.fit(recording.y)
    result: dict[str, Any] = {
        "file": str(path),
        "method": method,
        "n_steps": int(recording.y.shape[0]),
        "change_points": np.asarray(segmenter.change_points_).tolist(),
        "labels": np.asarray(segmenter.labels_).tolist(),
        "segments": [list(map(int, s)) for s in segmenter.segments_],
    }
    if method == "deep":  # the lengths and the criterion it used
        result["criterion"] = {
            "window": int(segmenter.window_),
            "min_duration": int(segmenter.min_duration_),
            "change_point_cost_nats": float(segmenter.penalty_),
        }
    if recording.gaps or recording.dropped:  # what reading a bag found
        result["recording"] = {"gaps_seconds": recording.gaps, "dropped_repeated_stamps": recording.dropped}
    return result


def _folder_demonstrations(path: str, settings: dict[str, Any], task: str) -> tuple[list[Any], Any]:
    """The demonstrations in a folder (every trajectory file, or bag with ``topic``, in it) and their times."""
    from .exceptions import DataFileError
    from .io import read_demonstrations

    folder = Path(path)
    if not folder.is_dir() or is_bag(folder):
        raise DataFileError(f"batch {task} takes one folder of demonstrations per model; {path!r} is not one")
    files = sorted(p for p in folder.iterdir() if (p.is_file() and p.suffix.lower() in _SUFFIXES) or is_bag(p))
    if not files:
        raise DataFileError(f"{path!r} holds no demonstration file")
    return read_demonstrations(files, settings.get("topic"), settings.get("fields"))


def learn_folder(path: str, settings: dict[str, Any]) -> Any:
    """Learn one ProMP from the demonstrations in a folder.

    ``settings``: ``n_basis``, ``topic``, ``fields``. What ``segpromp learn FILES...`` does for
    one task's demonstrations; returns the fitted ProMP.
    """
    from .promp import ProMP

    demos, times = _folder_demonstrations(path, settings, "learn")
    return ProMP(n_basis=settings.get("n_basis", 20)).fit(demos, t=times)


def learn_skill(demos: list[Any], times: Any, settings: dict[str, Any], contexts: Any = None) -> Any:
    """Fit a :class:`~segpromp.skill.Skill`: what ``segpromp skill learn`` and a batch skill task do.

    ``settings``: ``method`` (``"deep"``, the default, or ``"spectral"``), ``seed``,
    ``quaternion_dims``, ``quaternion_order``, ``structure`` (default ``"auto"``),
    ``verbose`` (the deep segmenter's training progress; default False).
    """
    from . import segmentation
    from .skill import Skill

    seed = settings.get("seed", 0)
    if settings.get("method", "deep") == "spectral":
        segmenter = segmentation.SpectralSegmenter(random_state=seed)
    else:
        segmenter = segmentation.DeepSegmenter(random_state=seed, verbose=bool(settings.get("verbose")))
    skill = Skill(segmenter=segmenter, quaternion_dims=settings.get("quaternion_dims"),
                  quaternion_order=settings.get("quaternion_order", "xyzw"), structure=settings.get("structure", "auto"),
                  random_state=seed)
    return skill.fit(demos, t=times, contexts=contexts)


def skill_folder(path: str, settings: dict[str, Any]) -> Any:
    """Learn one :class:`~segpromp.skill.Skill` from the demonstrations in a folder (:func:`learn_skill`).

    ``settings``: those of :func:`learn_skill`, and ``topic``, ``fields``; returns the fitted skill.
    """
    demos, times = _folder_demonstrations(path, settings, "skill")
    return learn_skill(demos, times, settings)


TASKS = {"segment": segment_file, "learn": learn_folder, "skill": skill_folder}


def _run_task(task: str, path: str, settings: dict[str, Any]) -> tuple[str, Any, float]:
    """On a worker: ``("done", result, seconds)`` or ``("failed", message, seconds)``; never raises.

    Torch, where a task uses it, trains on one thread (``DeepSegmenter`` sees to that), and
    ``OMP_NUM_THREADS=1`` keeps the numerical libraries to one thread per worker process.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    start = time.perf_counter()
    try:
        return "done", TASKS[task](path, settings), time.perf_counter() - start
    except Exception as exc:  # a task that fails for any reason fails alone, with its reason
        return "failed", f"{type(exc).__name__}: {exc}", time.perf_counter() - start


def _read_manifest(path: Path) -> dict[str, dict[str, Any]]:
    """The latest complete line per input (a line cut by a kill is ignored)."""
    latest: dict[str, dict[str, Any]] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(entry, dict) and "input" in entry:
                latest[entry["input"]] = entry
    return latest


def _append(manifest: Path, entry: dict[str, Any]) -> None:
    with open(manifest, "a", encoding="utf-8") as handle:
        handle.write(json.dumps(entry) + "\n")
        handle.flush()
        os.fsync(handle.fileno())


def _output_name(path: Path, content: str, suffix: str) -> str:
    return f"{path.stem if path.is_file() else path.name}-{content[:12]}{suffix}"


def run_batch(
    task: str,
    inputs: Sequence[str | Path],
    out_dir: str | Path,
    settings: dict[str, Any],
    workers: int = 2,
    scheduler: str | None = None,
    verbose: bool = True,
) -> dict[str, Any]:
    """Run ``task`` on every input on a Dask cluster; returns counts (``done``, ``skipped``, ``failed``).

    Parameters
    ----------
    task : {"segment", "learn", "skill"}
        ``segment``: each recording (:func:`segment_file`, a JSON result); ``learn``: each
        folder of demonstrations (:func:`learn_folder`, a ProMP model file).
    inputs : sequence of str or Path
        Files, folders or glob patterns (see :func:`expand_inputs`).
    out_dir : str or Path
        Folder for one JSON result per input and ``manifest.jsonl``.
    settings : dict
        The task's settings (``segment``: ``method``, ``n_states``, ``seed``, ``topic``, ``fields``;
        ``learn``: ``n_basis``, ``topic``, ``fields``).
    workers : int
        Worker processes of the embedded ``LocalCluster`` (one thread each); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to use instead.
    verbose : bool
        Show progress.
    """
    if task not in TASKS:
        raise ValidationError(f"task must be one of {sorted(TASKS)}, got {task!r}")
    require("distributed", "batch", "Batch runs")
    from distributed import Client, LocalCluster, as_completed

    paths = expand_inputs(inputs, folders=task != "segment")
    if not paths:
        raise ValidationError("the inputs name no recording")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for debris in out.glob(".*.part.*"):  # what a killed run was writing: never a result
        debris.unlink(missing_ok=True)
    manifest = out / MANIFEST
    key = json.dumps({"task": task, **settings}, sort_keys=True)
    previous = _read_manifest(manifest)
    todo, entries, skipped = [], {}, 0
    for path in paths:
        try:
            content = _content_hash(path)
        except OSError as exc:
            content = ""
            entries[str(path)] = {"input": str(path), "hash": "", "settings": key, "status": "failed",
                                  "error": f"{type(exc).__name__}: {exc}", "seconds": 0.0, "output": None}
            continue
        before = previous.get(str(path))
        if (before and before.get("status") == "done" and before.get("hash") == content and before.get("settings") == key
                and before.get("output") and (out / before["output"]).is_file()):
            entries[str(path)] = before
            skipped += 1
        else:
            todo.append((path, content))
    for entry in entries.values():
        if entry["status"] == "failed":
            _append(manifest, entry)

    if todo:
        cluster = None if scheduler else LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                      dashboard_address=None, env={"OMP_NUM_THREADS": "1"})
        client = Client(scheduler if scheduler else cluster)
        bar = progress(len(todo), f"segpromp batch {task}", enabled=verbose, unit="recording")
        try:
            futures = {client.submit(_run_task, task, str(path), settings, pure=False): (path, content) for path, content in todo}
            for future in as_completed(futures):
                path, content = futures[future]
                status, result, seconds = future.result()
                entry = {"input": str(path), "hash": content, "settings": key, "status": status,
                         "error": None, "seconds": seconds, "output": None}
                if status == "done":  # the result is in place before the manifest says so
                    if task != "segment":  # a model: a ProMP or a Skill
                        name = _output_name(path, content, ".npz")
                        result.save(out / name)
                    else:
                        name = _output_name(path, content, ".json")
                        write_text(out / name, json.dumps(result) + "\n")
                    entry["output"] = name
                else:
                    entry["error"] = result
                _append(manifest, entry)
                entries[str(path)] = entry
                bar.update()
        finally:
            bar.close()
            client.close()
            if cluster is not None:
                cluster.close()
    # one line per input, the latest, replacing the log of every attempt
    with atomic_path(manifest) as temporary:
        temporary.write_text("".join(json.dumps(entries[str(p)]) + "\n" for p in paths), encoding="utf-8")
    statuses = [entries[str(p)]["status"] for p in paths]
    return {"inputs": len(paths), "done": statuses.count("done") - skipped, "skipped": skipped,
            "failed": statuses.count("failed"), "manifest": str(manifest)}
