"""The project's error hierarchy: every error names what is wrong, so the CLI can print one line."""


class SortCellError(Exception):
    """Base class of every error SortCell raises on bad input or an impossible request."""


class SceneError(SortCellError):
    """A scene file is malformed or describes an impossible cell (names the file and the field)."""


class RobotError(SortCellError):
    """A robot model is missing or inconsistent."""


class UnreachableError(SortCellError):
    """IK found no joint configuration for a required tool pose."""
