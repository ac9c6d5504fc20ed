"""Small helpers for the page's GUI handles, shared by the batch and the line controls."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

import numpy as np
import viser

if TYPE_CHECKING:
    from viser._gui_handles import GuiProgressBarHandle, _GuiInputHandle  # _GuiInputHandle: every input's base

T = TypeVar("T")


def number_text(value: float) -> str:
    """A number as its box shows it: shortest exact form, no float noise (0.03, not 0.030000000000000002)."""
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def set_value(handle: _GuiInputHandle[T], value: T) -> None:
    """`handle.value = value`: sends the value to the browser and runs the handle's update callbacks."""
    # viser defines the `value` setter apart from its getter (another method sits between), so mypy
    # sees only the getter and takes the property as read-only; at run time it is settable.
    handle.value = value  # type: ignore[misc]


class StatusPanel:
    """What a folder that runs jobs shows: a status line, a progress bar and a refusal or failure in plain
    sight; markdown is sent only when it changed (the playback loop updates many times a second)."""

    status: viser.GuiMarkdownHandle
    progress: GuiProgressBarHandle
    error: viser.GuiMarkdownHandle
    _shown: dict[str, str]  # markdown last sent per element

    def set_markdown(self, handle: viser.GuiMarkdownHandle, key: str, text: str) -> None:
        if self._shown.get(key) != text:
            self._shown[key] = text
            handle.content = text

    def show_error(self, text: str) -> None:
        """A refusal or failure, in plain sight under the buttons; empty text hides it."""
        self.set_markdown(self.error, "error", f"**⚠ {text}**" if text else "")
        self.error.visible = bool(text)

    def show_status(self, text: str, fraction: float | None) -> None:
        self.set_markdown(self.status, "status", text)
        if fraction is None:
            self.progress.visible = False
        else:
            set_value(self.progress, float(np.clip(100.0 * fraction, 0.0, 100.0)))
            self.progress.visible = fraction < 1.0

    def show_progress_from_zero(self) -> None:
        """A job was accepted: its bar shows at once, empty."""
        set_value(self.progress, 0.0)
        self.progress.visible = True
