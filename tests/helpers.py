"""Helpers shared by the tests (import them from here, not from conftest)."""
from __future__ import annotations

from riser_core.params import load_params


def params_with(*sets: str, **kw):
    """Paper parameters with `--set`-style overrides."""
    return load_params(sets=list(sets), **kw)
