"""Which arithmetic ``where`` runs its hottest per-frame loops with: compiled (numba) when
it is installed, numpy otherwise.

The numpy code beside each caller is the reference and stays; the compiled loops
(_compiled.py) give the same figures to rounding, several times faster on the small arrays
a frame has, where numpy's cost is its per-call overhead (docs/benchmarks.md, "How
where's loops are compiled").
``WHERE_KERNELS=numpy`` in the environment keeps the reference, for comparison.
"""
from __future__ import annotations

import os
import time
from types import ModuleType

#: Environment variable that chooses the arithmetic: ``numpy`` for the reference.
ENVIRONMENT = "WHERE_KERNELS"

_state: dict[str, ModuleType | None] = {}
#: Seconds the compiled kernels took to load (compiled afresh, or read from numba's cache),
#: for the nodes' start-up log; None before.
load_seconds: float | None = None


def compiled() -> ModuleType | None:
    """The compiled kernels, or None for the numpy reference. Loaded on first use, so a
    process that never fuses with ``where`` does not pay numba's import."""
    if "module" not in _state:
        _state["module"] = _load()
    return _state["module"]


def use(choice: str) -> None:
    """Choose ``compiled`` or ``numpy`` for the calls from now on (the tests run both)."""
    if choice not in ("compiled", "numpy"):
        raise ValueError(f"kernels: unknown choice {choice!r} (compiled or numpy)")
    _state["module"] = _load() if choice == "compiled" else None


def name() -> str:
    """``compiled`` or ``numpy``: which arithmetic runs (for reports and benchmarks)."""
    return "numpy" if compiled() is None else "compiled"


def describe() -> str:
    """What runs where's hottest loops, for a start-up log line."""
    if compiled() is None:
        why = f"{ENVIRONMENT}=numpy" if _reference_asked() else "numba is not installed"
        return f"where's kernels: numpy reference ({why})"
    return f"where's kernels: compiled, loaded in {load_seconds:.1f} s"


def _reference_asked() -> bool:
    return os.environ.get(ENVIRONMENT, "").strip().lower() == "numpy"


def _load() -> ModuleType | None:
    global load_seconds
    if _reference_asked():
        return None
    started = time.perf_counter()
    try:
        from . import _compiled
    except ImportError:
        return None
    if load_seconds is None:        # the first load; later ones find the module imported
        load_seconds = time.perf_counter() - started
    return _compiled
