"""What every benchmark script shares: printing its JSON result and writing it to ``--out``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def emit(result: dict[str, Any], out: Path | None) -> dict[str, Any]:
    """Print ``result`` as JSON and, if ``out`` is given, write it there too; returns ``result``."""
    text = json.dumps(result, indent=2)
    print(text)
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    return result
