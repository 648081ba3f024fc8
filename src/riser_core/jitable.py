"""Functions that run as plain Python where Python calls them and compile into the kernels that call them.

The thruster's arithmetic (backlash (4), its limits and lag, the thruster faults, the plant's input guard) runs
once per command in a thruster process and once per sample inside the compiled loops. Decorated with
`jitable`, such a function is an ordinary Python function: a process that only calls it from Python (the
simulated thruster node, the Modbus drive emulator) never imports numba, which would cost it more CPU at
start-up (~0.6-0.9 s: numba's import and its registries) than the function costs over a whole run. A compiled
kernel that calls it compiles it in (numba's `register_jitable`): the same source, the same float64
operations in the same order, so a thruster process and the headless loop give the same numbers bit for bit
(tests/graph/test_ros_graph.py runs both and compares).

Registration needs numba: riser_core._cache, which every kernel module imports first, calls `register_pending`
once numba is imported; a function decorated after that is registered at once. A kernel of one's own that calls
such a function imports riser_core._cache first, as the package's kernel modules do (numba otherwise sees a
plain Python function: "Untyped global name").
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

Fn = TypeVar("Fn", bound=Callable[..., Any])

_pending: list[Callable[..., Any]] = []
_numba_ready = False


def jitable(fn: Fn) -> Fn:
    """Mark a function as callable from compiled kernels; returns the function itself.

    Never inlined by numba (register_jitable's inline='never'): with numba 0.68, inlining such an overload at
    numba's IR level (inline='always') into runs/loops.control_sample changed the fused loop's controller
    output from its 118th sample on (tests/core/test_exact.py's sample-by-sample comparison found it); a call
    that LLVM may inline gives the same numbers as before, bit for bit."""
    if _numba_ready:
        _register(fn)
    else:
        _pending.append(fn)
    return fn


def register_pending() -> None:
    """Register every function marked so far with numba (riser_core._cache calls this after importing numba)."""
    global _numba_ready
    _numba_ready = True
    while _pending:
        _register(_pending.pop(0))


def _register(fn: Callable[..., Any]) -> None:
    from numba.extending import register_jitable

    register_jitable(inline="never")(fn)
