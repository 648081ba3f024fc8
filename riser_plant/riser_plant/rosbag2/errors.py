"""The error of the bag tools: a bag that cannot be used; the message says what and why."""
from __future__ import annotations

from riser_core.errors import RiserError


class BagError(RiserError):
    """A bag that cannot be used (missing, not a bag, unknown topic ...); the message says what and why."""
