"""A browser tab without a browser: a websocket client speaking viser's protocol to a planner server.

It reports a camera (which is when viser counts a client as connected), reads everything the server sends
(counting the bytes) and can send what a person's typing or clicking sends. The tests drive pages with it
and the frame benchmark measures what a tab is sent; Chromium is only needed to test the page itself.
"""

from __future__ import annotations

import threading

import msgspec
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": [1.0, 0.0, 0.0, 0.0],
    "position": [0.4, -0.6, 0.5],
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 600,
    "image_width": 800,
    "look_at": [0.0, 0.0, 0.0],
    "up_direction": [0.0, 0.0, 1.0],
}


class HeadlessTab:
    """One connected tab of the server on 127.0.0.1:`port`; `received` counts the bytes it was sent."""

    def __init__(self, port: int) -> None:
        self.ws: ClientConnection = connect(
            f"ws://127.0.0.1:{port}", subprotocols=[Subprotocol(f"viser-v{viser.__version__}")], max_size=None
        )
        self.received = 0
        self.ws.send(msgspec.msgpack.encode(CAMERA))
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self) -> None:
        try:
            while True:
                self.received += len(self.ws.recv())
        except (ConnectionClosed, OSError):
            pass

    def send_update(self, handle: object, value: object) -> None:
        """What a browser sends when a person types into a box or clicks a button (buttons: value True);
        nothing stops a client from sending it for a disabled button, or sending a number for a text box."""
        uuid = handle._impl.uuid  # type: ignore[attr-defined]
        self.ws.send(
            msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})
        )

    def send_camera(self, *, position: object, look_at: object, width: int, height: int) -> None:
        """What a browser reports when its camera moves or its canvas changes size (width x height px)."""
        message = {**CAMERA, "position": [float(x) for x in position], "look_at": [float(x) for x in look_at]}  # type: ignore[attr-defined]
        self.ws.send(msgspec.msgpack.encode({**message, "image_width": width, "image_height": height}))

    def close(self) -> None:
        self.ws.close()
