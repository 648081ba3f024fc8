"""Shared fixtures. Helper functions live in helpers.py (and rosutil.py, bag_helpers.py, exact_beam.py)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # helpers, exact_beam and the other test modules

from riser_core.params import load_params  # noqa: E402


@pytest.fixture
def paper_params():
    return load_params()
