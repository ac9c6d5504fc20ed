"""Small helpers for the page's GUI handles, shared by the batch and the line controls."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from viser._gui_handles import _GuiInputHandle  # the base of every input handle, the progress bar's too

T = TypeVar("T")


def number_text(value: float) -> str:
    """A number as its box shows it: shortest exact form, no float noise (0.03, not 0.030000000000000002)."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def set_value(handle: _GuiInputHandle[T], value: T) -> None:
    """`handle.value = value`: sends the value to the browser and runs the handle's update callbacks."""
    # viser defines the `value` setter apart from its getter (another method sits between), so mypy
    # sees only the getter and takes the property as read-only; at run time it is settable.
    handle.value = value  # type: ignore[misc]
