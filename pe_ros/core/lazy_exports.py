"""Package names imported on first use (PEP 562), not with the package.

A module that needs one stage of a room (a bag conversion, a node) then does not pay for
every other stage's imports (numba kernels, scipy): issue 17's cold ``replay --to-rrd``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_getattr(package: str, exports: Mapping[str, tuple[str, ...]],
                 namespace: dict[str, Any]) -> Callable[[str], object]:
    """A module ``__getattr__`` for ``package`` that imports ``exports`` (relative module ->
    names) on first use and keeps each value in the package's ``namespace``."""
    where = {name: module for module, names in exports.items() for name in names}

    def __getattr__(name: str) -> object:
        if name in where:
            value = getattr(importlib.import_module(where[name], package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
