"""The suite's tiers: which parameters of a parametrized test run in the fast tier (`pytest -m "not slow"`).

A heavy parametrized test keeps a cheap case or two in the fast tier, so every module is exercised there;
its other cases carry the `slow` marker and run with the whole suite.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from typing import Any

import pytest


def slow_except(values: Iterable[Any], fast: Collection[Any], *, rows: bool = False) -> list[Any]:
    """`values` for pytest.mark.parametrize, each one not in `fast` marked slow (ids are unchanged).

    `rows=True` when the parametrize names several arguments, each value being a tuple of them.
    """

    def marked(v: Any) -> Any:
        return pytest.param(*v, marks=pytest.mark.slow) if rows else pytest.param(v, marks=pytest.mark.slow)

    return [v if v in fast else marked(v) for v in values]
