"""Sphinx configuration of the segpromp documentation (``make docs``; ``SEGPROMP_DOCS_QUICK=1`` skips running the gallery)."""

from __future__ import annotations

import datetime
import json
import os
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import segpromp  # noqa: E402

project = "segpromp"
release = version = segpromp.__version__
templates_path = ["_templates"]
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "cli_reference",
]
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json"]
html_theme = "pydata_sphinx_theme"
html_title = f"segpromp {release}"
autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = {"GL08"}  # a documented public object without a docstring fails the build
numpydoc_validation_exclude = {r"\._[^.]*$", r"\.__[^.]*__$"}  # private and special members
intersphinx_mapping = {}  # no network at build time
nitpicky = True  # a broken cross-reference fails the build
autodoc_typehints = "none"  # the docstrings state the types (numpydoc)
nitpick_ignore_regex = [(r"py:.*", r"(sklearn|numpy|scipy|torch|pathlib|matplotlib|dask|distributed)\..*")]  # no intersphinx offline
suppress_warnings = ["config.cache"]  # sphinx_gallery_conf holds the image scraper, a function

_SKLEARN_PLUMBING = {"get_params", "set_params", "get_metadata_routing"}


def _skip_member(app, what, name, obj, skip, options):
    """scikit-learn's estimator plumbing (get/set_params, set_*_request) is documented by scikit-learn;
    a module page leaves out what ``segpromp`` itself exports (it has its own page)."""
    if name in _SKLEARN_PLUMBING or (name.startswith("set_") and name.endswith("_request")):
        return True
    if what == "module" and name in segpromp.__all__:
        return True
    return skip


def setup(app):
    app.connect("autodoc-skip-member", _skip_member)

QUICK = os.environ.get("SEGPROMP_DOCS_QUICK") == "1"
# the examples write under results/examples/ of their folder; start each build from none
shutil.rmtree(HERE.parent / "examples" / "results", ignore_errors=True)


def _written_figures(block, block_vars, gallery_conf):
    """sphinx-gallery scraper: the figures an example saved under results/examples/ (it closes its figures)."""
    folder = Path("results") / "examples"
    seen = gallery_conf.setdefault("_segpromp_seen", set())
    images = []
    for path in sorted([*folder.glob("*.png"), *folder.glob("*.gif")]) if folder.is_dir() else []:
        if path.resolve() in seen:
            continue
        seen.add(path.resolve())
        target = Path(next(block_vars["image_path_iterator"])).with_suffix(path.suffix)
        shutil.copyfile(path, target)
        images.append(target)
    if not images:
        return ""
    src_dir = Path(gallery_conf["src_dir"])
    return "\n".join(f".. image:: /{img.relative_to(src_dir).as_posix()}\n   :width: 90%\n" for img in images)


sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r".*\.py",
    "plot_gallery": "False" if QUICK else "True",
    "image_scrapers": (_written_figures,),
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "reset_modules": (),
}


def _benchmark_tables() -> str:
    """The benchmark page's tables, from the JSON that ``make bench`` writes to results/bench/."""
    folder = HERE.parent / "results" / "bench"
    lines = []
    files = sorted(folder.glob("*.json")) if folder.is_dir() else []
    if not files:
        return "No benchmark results yet: run ``make bench`` (it writes ``results/bench/*.json``), then ``make docs``.\n"
    for path in files:
        if path.name == "summary.json":
            continue
        data = json.loads(path.read_text())
        measured = data.pop("measured", None)
        title = f"{path.stem}"
        if measured:
            origin = f"measured {measured['date']} on {measured['machine']} (Python {measured['python']}) by ``{measured['command']}``"
        else:  # a file from before the benchmarks recorded where they ran
            when = datetime.datetime.fromtimestamp(os.path.getmtime(path), datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
            origin = f"written {when} by ``benchmarks/{path.stem.split('_synthetic')[0]}.py`` (the file does not record the machine)"
        lines += [title, "-" * len(title), "", f"From ``results/bench/{path.name}``, {origin}; ``make bench`` runs them all.", ""]
        rows = list(_flatten(data))
        lines += [".. list-table::", "   :header-rows: 1", "", "   * - figure", "     - value"]
        for key, value in rows[:200]:
            lines += [f"   * - ``{key}``", f"     - {value}"]
        if len(rows) > 200:
            lines += ["", f"({len(rows) - 200} more values in the file.)"]
        lines.append("")
    return "\n".join(lines) + "\n"


def _flatten(value, prefix=""):
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from _flatten(inner, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(value, list) and value and all(isinstance(v, (dict, list)) for v in value):
        for i, inner in enumerate(value):
            yield from _flatten(inner, f"{prefix}[{i}]")
    else:
        text = json.dumps(value) if not isinstance(value, float) else f"{value:.6g}"
        yield prefix, text.replace("|", "/")[:160]


(HERE / "benchmark_tables.rst.inc").write_text(_benchmark_tables(), encoding="utf-8")
