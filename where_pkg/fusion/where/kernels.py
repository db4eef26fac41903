"""Which arithmetic ``where`` runs its hottest per-frame loops with: compiled (numba) when
it is installed, numpy otherwise.

The numpy code beside each caller is the reference and stays; the compiled loops
(_compiled.py) give the same figures to rounding, several times faster on the small arrays
a frame has, where numpy's cost is its per-call overhead (docs/benchmarks.md, "Fast path").
``WHERE_KERNELS=numpy`` in the environment keeps the reference, for comparison.
"""
from __future__ import annotations

import os
from types import ModuleType

#: Environment variable that chooses the arithmetic: ``numpy`` for the reference.
ENVIRONMENT = "WHERE_KERNELS"

_state: dict[str, ModuleType | None] = {}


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


def _load() -> ModuleType | None:
    if os.environ.get(ENVIRONMENT, "").strip().lower() == "numpy":
        return None
    try:
        from . import _compiled
    except ImportError:
        return None
    return _compiled
