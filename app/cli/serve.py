"""`sortcell serve`: the browser planner, after making sure it can listen where it was asked to."""

from __future__ import annotations

import argparse

from app.errors import SortCellError
from app.paths import DEFAULT_SCENE


def cmd_serve(args: argparse.Namespace) -> int:
    from app.ui import serve

    if not 0 <= args.port <= 65535:
        raise SortCellError(f"--port must be from 0 to 65535, got {args.port}")
    import socket

    try:  # viser retries other ports in silence when it cannot bind: find out first, and say so
        with socket.create_server((args.host, args.port)):
            pass
    except OSError as exc:
        raise SortCellError(
            f"--host {args.host} --port {args.port}: cannot listen there: {exc.strerror or exc}"
        ) from None
    serve(host=args.host, port=args.port, scene_path=args.scene, open_browser=args.open)
    return 0


def serve_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1: this machine only; any other address warns that the "
        "planner is then reachable from the network with no authentication)",
    )
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")
    p.add_argument("--scene", default=str(DEFAULT_SCENE), help="scene every new tab starts with")
    p.add_argument("--open", action="store_true", help="open a browser on the page")
    p.set_defaults(func=cmd_serve)
