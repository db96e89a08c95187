"""Batch runs (issue 18 target): 200 synthetic recordings of 5 000 x 7 steps, ``batch segment --method spectral``.

Throughput (recordings per second) of ``segpromp.batch.run_batch`` on an embedded Dask
``LocalCluster`` with 1 and 2 single-threaded worker processes (target: 2 workers at least
1.6x one on these 2-core machines), and the overhead per recording against the peer, a
plain in-process loop over the same recordings (``segment_file``, no Dask, no manifest),
timed in the same run. Cluster start-up is included in the batch times.

Usage: ``python benchmarks/batch.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

import segpromp as sp
from _common import emit
from segpromp.batch import run_batch, segment_file

SETTINGS = {"method": "spectral", "n_states": None, "seed": 0, "topic": None, "fields": None}


def progress(message: str) -> None:
    print(f"[batch bench] {message}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="40 recordings instead of 200")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    n_recordings = 40 if args.quick else 200
    result: dict[str, Any] = {"benchmark": "batch", "n_recordings": n_recordings, "n_steps": 5000, "n_dims": 7}
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        progress(f"writing {n_recordings} recordings")
        paths = []
        for i in range(n_recordings):
            y, _ = sp.datasets.synthetic_task(5000, 8, 7, random_state=i)
            paths.append(str(sp.io.write_trajectory(folder / "in" / f"rec{i:03d}.npz", y)))
        progress("plain loop (the peer)")
        start = time.perf_counter()
        with threadpool_limits(1):  # as one worker process has
            for path in paths:
                segment_file(path, SETTINGS)
        loop = time.perf_counter() - start
        seconds = {}
        for workers in (1, 2):
            progress(f"run_batch with {workers} worker(s)")
            start = time.perf_counter()
            summary = run_batch("segment", [folder / "in"], folder / f"out{workers}", SETTINGS, workers=workers, verbose=False)
            seconds[workers] = time.perf_counter() - start
            assert summary["done"] == n_recordings, summary
    result.update(
        {
            "plain_loop_seconds": loop,
            "batch_1_worker_seconds": seconds[1],
            "batch_2_workers_seconds": seconds[2],
            "throughput_1_worker_per_s": n_recordings / seconds[1],
            "throughput_2_workers_per_s": n_recordings / seconds[2],
            "speedup_2_over_1": seconds[1] / seconds[2],
            "overhead_per_recording_ms_1_worker_vs_loop": 1e3 * (seconds[1] - loop) / n_recordings,
            "targets": {"speedup_2_over_1_min": 1.6},
        }
    )
    return emit(result, args.out)


if __name__ == "__main__":
    main()
