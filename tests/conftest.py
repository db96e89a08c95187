"""Shared test settings."""

from __future__ import annotations

import os
import sys
from typing import Iterator

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "segpromp", max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "segpromp"))


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    """Close the figures a test leaves open (tests look at figures they are returned, without saving them)."""
    yield
    if "matplotlib.pyplot" in sys.modules:  # never import it: `import segpromp` must stay light
        sys.modules["matplotlib.pyplot"].close("all")
