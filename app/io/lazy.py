"""Names a package exports but loads on first use, so importing the package, or one module of it, stays light.

The line, the verifier and the experiments re-export their public names this way: the command line's
`line --help` asks one module of the line for its policies' names, and must not load the engine with it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def lazy_exports(package: str, where: Mapping[str, str]) -> tuple[Callable[[str], Any], list[str]]:
    """A module-level `__getattr__` that imports `package.<where[name]>` when `name` is first asked for, and
    the package's `__all__`."""

    def __getattr__(name: str) -> Any:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(import_module(f"{package}.{where[name]}"), name)

    return __getattr__, sorted(where)
