"""What every benchmark script shares: printing its JSON result and writing it to ``--out``."""

from __future__ import annotations

import datetime
import json
import os
import platform
import sys
from pathlib import Path
from typing import Any


def provenance() -> dict[str, Any]:
    """Where and when a result was measured, and the command that measured it."""
    return {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPU(s), {platform.processor() or platform.platform()}",
        "python": platform.python_version(),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": " ".join(["python", *[Path(sys.argv[0]).as_posix() if i == 0 else a for i, a in enumerate(sys.argv)]]),
    }


def emit(result: dict[str, Any], out: Path | None) -> dict[str, Any]:
    """Print ``result`` as JSON (with its :func:`provenance` under ``"measured"``) and, if ``out`` is given, write it there too."""
    result = {"measured": provenance(), **result}
    text = json.dumps(result, indent=2)
    print(text)
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    return result


def emit_table(rows: list[str], out: Path | None) -> None:
    """Print a Markdown table and, if ``out`` (the JSON's path) is given, write it next to it as ``.md``."""
    text = "\n".join(rows)
    print(text)
    if out:
        out.with_suffix(".md").write_text(text + "\n")
