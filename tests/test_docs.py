"""The documentation builds offline with warnings as errors, every public name has a page, and no internal link is broken."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

import segpromp

ROOT = Path(__file__).resolve().parent.parent
pytest.importorskip("sphinx")
pytest.importorskip("numpydoc")
pytest.importorskip("sphinx_gallery")
pytest.importorskip("pydata_sphinx_theme")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    source = tmp_path_factory.mktemp("docs") / "docs"
    shutil.copytree(ROOT / "docs", source, ignore=shutil.ignore_patterns("_build", "generated", "auto_examples"))
    out = source / "_build" / "html"
    env = {**os.environ, "SEGPROMP_DOCS_QUICK": "1"}  # the gallery's scripts run in tests/test_examples.py
    # conf.py finds the examples and results beside the docs folder: point it at the repository's
    (source.parent / "examples").symlink_to(ROOT / "examples")
    (source.parent / "results").symlink_to(ROOT / "results") if (ROOT / "results").exists() else None
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", str(source), str(out)],
                         env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-4000:]
    return out


def test_every_public_name_has_a_page(site: Path) -> None:
    generated = {p.stem for p in (site / "generated").glob("*.html")}
    # the submodules that have no page of their own are documented through their parts
    pages = {"metrics": "segpromp.segmentation.metrics", "segmentation": "segpromp.segmentation.base"}
    missing = [name for name in segpromp.__all__ if name != "__version__" and pages.get(name, f"segpromp.{name}") not in generated]
    assert not missing, (missing, sorted(generated)[:40])


def test_the_cli_reference_lists_every_subcommand(site: Path) -> None:
    from segpromp.cli import build_parser

    text = (site / "cli.html").read_text()
    commands = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction").choices
    assert all(f"segpromp {name}" in text for name in commands)


def test_no_internal_link_is_broken(site: Path) -> None:
    broken = []
    for page in site.rglob("*.html"):
        if "_static" in page.parts:  # the theme's own templates
            continue
        for href in re.findall(r'href="([^"]+)"', page.read_text(errors="replace")):
            url = urlparse(href)
            if url.scheme or href.startswith(("#", "mailto:", "//")):
                continue
            target = (page.parent / unquote(url.path)).resolve()
            if url.path and not target.exists():
                broken.append(f"{page.relative_to(site)} -> {href}")
    assert not broken, broken[:20]
