"""
The paper's experiment
======================

The paper's experiment end to end: its synthetic trajectory (Algorithm 2), its baseline (a 10-basis
ProMP and peaks + KMeans, Algorithm 3) next to segpromp's pipeline, and its figures.

Run: ``.venv/bin/python examples/paper_experiment.py``; writes ``results/examples/paper/report.json``
and the figures beside it (what ``make demo`` does, in its own folder).
"""

from segpromp.experiment import format_table, run_paper_experiment

report = run_paper_experiment("results/examples/paper", seed=0, verbose=False)
print(format_table(report))

# the paper's three figures, for the gallery
import shutil  # noqa: E402
from pathlib import Path  # noqa: E402

for name in ("fig1_disturbances.png", "fig2_segmentation.png", "fig3_reconstruction.png"):
    shutil.copyfile(Path("results/examples/paper") / name, Path("results/examples") / name)
