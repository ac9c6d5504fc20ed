"""The browser planner, the only package that imports viser: `serve()` runs it, `start()` in the background."""

from app.ui.app import PlannerServer, ServeSettings, serve, start

__all__ = ["PlannerServer", "ServeSettings", "serve", "start"]
