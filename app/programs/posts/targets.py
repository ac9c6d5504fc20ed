"""The posts by target name: which robots each fits, and the one call that words a program for it."""

from __future__ import annotations

from typing import Any

from app.errors import Argument
from app.programs.posts import gcode, rapid
from app.programs.posts.common import PostError, Target, check_fit

TARGETS: dict[str, Target] = {rapid.TARGET.name: rapid.TARGET, gcode.TARGET.name: gcode.TARGET}
TARGET_NAMES = tuple(TARGETS)


def target_of(name: str) -> Target:
    """The target called `name`."""
    if name not in TARGETS:
        raise PostError(Argument("target", name), f": no such target; choose {', '.join(TARGET_NAMES)}")
    return TARGETS[name]


def check_target(program: dict[str, Any], name: str, *, source: str = "<program>") -> None:
    """Refuse a program whose robot the target does not fit (by its joint structure), naming one that does."""
    check_fit(program, target_of(name), tuple(TARGETS.values()), source)


def post_program(
    program: dict[str, Any], name: str, *, source: str = "<program>", robot_id: str | None = None
) -> str:
    """The text of a validated program (sortcell.program/1 JSON) for target `name`.

    The caller verifies the program first (`sortcell post` does): a post words what the program says and
    checks only that its robot fits the target. `robot_id` names a robot of a cell (its RAPID module name).
    """
    check_target(program, name, source=source)
    if name == rapid.TARGET.name:
        return rapid.post_rapid(program, module=rapid.module_name(robot_id))
    return gcode.post_gcode(program)
