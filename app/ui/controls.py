"""The planner page's control values: parsing and validation into frozen settings, with messages a person reads."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from app.errors import SortCellError
from app.paths import SCENES_DIR
from app.planning import GA_PLANNERS, PLANNER_NAMES

RANDOM_SCENE = "random"
BATCH, LINE = "batch", "line"  # a tab's two modes: one batch cell, or a sorting line

# Ranges the page accepts. The library accepts more (population up to 100 000), but a plan the page
# starts should finish in seconds; the command line is the place for very long runs.
SEED_RANGE = (0, 2**31 - 1)
SEEDS_RANGE = (1, 10)  # the line's stream seeds run at once for the steady figures' intervals
CUBES_RANGE = (1, 60)  # beyond, a plan takes seconds and the exact optimum is out of reach
SPEED_RANGE = (0.001, 0.5)  # m/s
POPULATION_RANGE = (2, 5000)
GENERATIONS_RANGE = (1, 10_000)
RATE_RANGE = (0.0, 1.0)


class InputError(SortCellError):
    """A value typed into a control is refused; the message names the control and says what it accepts."""


@dataclass(frozen=True, kw_only=True)
class SceneSettings:
    """Which cell to load: a scene file (or a random scene from a seed and a cube count), robot, belt speed."""

    scene: str  # a key of scene_files(), or RANDOM_SCENE
    scene_seed: int
    n_cubes: int
    robot: str
    speed: float  # m/s


@dataclass(frozen=True, kw_only=True)
class PlanSettings:
    """Which planner to run and with what parameters; the GA parameters are None for the other planners."""

    planner: str
    seed: int
    population: int | None = None
    generations: int | None = None
    mutation_rate: float | None = None
    crossover_rate: float | None = None

    def ga_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for run_planner's GA parameters (empty for the non-GA planners)."""
        if self.planner not in GA_PLANNERS:
            return {}
        return {
            "population": self.population,
            "generations": self.generations,
            "mutation_rate": self.mutation_rate,
            "crossover_rate": self.crossover_rate,
        }


def scene_files(extra: Path | None = None) -> dict[str, Path]:
    """Scene choices by label: every file in scenes/ by its name, plus `extra` (if outside scenes/) by its path."""
    files = {p.name: p for p in sorted(SCENES_DIR.glob("*.json"))}
    if extra is not None and Path(extra).resolve() not in {p.resolve() for p in files.values()}:
        files[str(extra)] = Path(extra)
    return files


def scene_label(path: Path, files: dict[str, Path]) -> str:
    """The label under which `path` appears among the scene choices."""
    for label, p in files.items():
        if Path(p).resolve() == Path(path).resolve():
            return label
    return str(path)


def accepted_whole(lo: int, hi: int) -> str:
    """What a whole-number control accepts, as its hint and its refusals say it."""
    return f"a whole number from {lo} to {hi}"


def accepted_number(lo: float, hi: float, unit: str = "") -> str:
    """What a number control accepts, as its hint and its refusals say it."""
    return f"a number from {lo:g} to {hi:g}" + (f" {unit}" if unit else "")


def parse_int(label: str, raw: Any, lo: int, hi: int) -> int:
    """A whole number in [lo, hi] from a control value (int, integral float or text), else InputError."""
    accepted = accepted_whole(lo, hi)
    refusal = f"{label} must be {accepted} (got {_shown(raw)})"
    if isinstance(raw, bool):
        raise InputError(refusal)
    if isinstance(raw, str):
        text = _typed_text(label, raw, accepted)
        if _INT_TEXT.fullmatch(text):
            raw = int(text)
        elif _FLOAT_TEXT.fullmatch(text):
            raw = float(text)  # "1e3" is a whole number too; "1e999" reads as inf and is refused below
        else:
            raise InputError(refusal)
    if isinstance(raw, float):
        if not math.isfinite(raw) or not raw.is_integer():
            raise InputError(refusal)
        raw = int(raw)
    if not isinstance(raw, int) or not lo <= raw <= hi:
        raise InputError(refusal)
    return raw


def parse_float(label: str, raw: Any, lo: float, hi: float, *, unit: str = "") -> float:
    """A finite number in [lo, hi] from a control value (number or text), else InputError."""
    accepted = accepted_number(lo, hi, unit)
    refusal = f"{label} must be {accepted} (got {_shown(raw)})"
    if isinstance(raw, bool):
        raise InputError(refusal)
    if isinstance(raw, str):
        text = _typed_text(label, raw, accepted)
        if not _FLOAT_TEXT.fullmatch(text):
            raise InputError(refusal)
        raw = float(text)
    if not isinstance(raw, int | float) or not math.isfinite(raw) or not lo <= raw <= hi:
        raise InputError(refusal)
    return float(raw)


# What a person types as a number: plain decimal digits, one point, an optional exponent. Python's own
# int() and float() accept more, and a control must not: "0.5_5" (digit grouping) would read as 0.55,
# "nan", "inf" and "infinity" as numbers, and non-ASCII digits ("٣") as their values.
_INT_TEXT = re.compile(r"[+-]?[0-9]+")
_FLOAT_TEXT = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
MAX_NUMBER_TEXT = 40  # characters; no value a control accepts needs more, and a longer one is not parsed


def _typed_text(label: str, raw: str, accepted: str) -> str:
    """The stripped text of a number box; an empty or absurdly long box is refused here, naming the control."""
    text = raw.strip()
    if not text:
        raise InputError(f"{label} is empty: type {accepted}")
    if len(text) > MAX_NUMBER_TEXT:
        raise InputError(f"{label} must be {accepted} (got {len(text)} characters)")
    return text


def parse_choice(label: str, raw: Any, choices: tuple[str, ...] | list[str]) -> str:
    if raw not in choices:
        raise InputError(f"{label} must be one of {', '.join(choices)} (got {_shown(raw)})")
    return str(raw)


def parse_scene_settings(
    *, scene: Any, scene_seed: Any, n_cubes: Any, robot: Any, speed: Any, scenes: list[str], robots: list[str]
) -> SceneSettings:
    """Validate the scene controls; the first bad value raises InputError naming its control."""
    return SceneSettings(
        scene=parse_choice("Scene", scene, [*scenes, RANDOM_SCENE]),
        scene_seed=parse_int("Scene seed", scene_seed, *SEED_RANGE),
        n_cubes=parse_int("Cubes", n_cubes, *CUBES_RANGE),
        robot=parse_choice("Robot", robot, robots),
        speed=parse_float("Belt speed", speed, *SPEED_RANGE, unit="m/s"),
    )


def parse_plan_settings(
    *,
    planner: Any,
    seed: Any,
    population: Any,
    generations: Any,
    mutation_rate: Any,
    crossover_rate: Any,
) -> PlanSettings:
    """Validate the planner controls; GA parameters are checked (and kept) only for the GA planners."""
    name = parse_choice("Planner", planner, PLANNER_NAMES)
    plan_seed = parse_int("Planner seed", seed, *SEED_RANGE)
    if name not in GA_PLANNERS:
        return PlanSettings(planner=name, seed=plan_seed)
    return PlanSettings(
        planner=name,
        seed=plan_seed,
        population=parse_int("Population", population, *POPULATION_RANGE),
        generations=parse_int("Generations", generations, *GENERATIONS_RANGE),
        mutation_rate=parse_float("Mutation rate", mutation_rate, *RATE_RANGE),
        crossover_rate=parse_float("Crossover rate", crossover_rate, *RATE_RANGE),
    )


def _shown(raw: Any) -> str:
    text = repr(raw) if isinstance(raw, str) else str(raw)
    return text if len(text) <= 40 else text[:37] + "..."


# ------------------------------------------------------------------------------------------- line mode
NO_COMPARISON = "nothing"
OWN_MOTION = "robot's own"
ROBOTS_RANGE = (1, 4)
LINE_SPEED_RANGE = (0.005, 1.0)  # m/s
FEED_RATE_RANGE = (0.05, 10.0)  # cubes/s
CAMERA_RANGE = (0.0, 5.0)  # m from the belt's start (a camera past the belt's end is refused with the layout)
DURATION_RANGE = (1.0, 600.0)  # s of feed; the command line runs longer lines
MIX_SHARE_RANGE = (0.0, 1.0)  # each material's share of the feed; together they sum to 1
MIX_TOL = 1e-6  # the shares typed must sum to 1 within this (a scene file's own tolerance)


@dataclass(frozen=True, kw_only=True)
class LineSettings:
    """A line run as the line controls describe it: layout, belt and feed, and how it is planned."""

    scene: str  # a key of the line scene files
    models: tuple[str, ...]  # robot models, upstream first (1 to 4)
    speed: float  # m/s
    rate_per_s: float  # cubes a second
    mix: tuple[float, ...]  # share of each material, in the scene's order (summing to 1)
    camera_at_m: float
    duration_s: float
    seed: int
    policy: str
    planner: str
    motion: str | None  # None: each robot's own profile
    compare: str  # NO_COMPARISON, "policy: P", "robots: N" or "layout: F"
    hindsight: bool
    seeds: int = 1  # stream seeds seed, seed + 1, ...: the steady figures over them, with intervals


def mix_label(material: str) -> str:
    """The label of a material's Mix box, as the page shows it and its refusals name it."""
    return f"Mix: {material}"


def comparison_choices(
    n_robots: int,
    policies: tuple[str, ...] | list[str],
    layouts: tuple[str, ...] | list[str] = (),
    *,
    policy: str | None = None,
) -> list[str]:
    """What a run can be compared with on the same stream: another policy than `policy` (several robots),
    the first N robots, or another line scene's robots (`layouts`: the other line scenes). Only what
    differs from the run itself is offered."""
    out = [NO_COMPARISON]
    if n_robots > 1:
        out += [f"policy: {p}" for p in policies if p != policy]
    out += [f"robots: {n}" for n in range(1, n_robots)]
    out += [f"layout: {name}" for name in layouts]
    return out


def parse_mix(raw: Any, materials: list[str]) -> tuple[float, ...]:
    """One share per material (`raw`: material -> its Mix box's text), in the scene's material order; each
    0 to 1 and together 1 (within MIX_TOL): a mix that does not sum to 1 is refused, never normalised."""
    boxes = [mix_label(m) for m in materials]
    if not isinstance(raw, dict):
        raise InputError(f"{', '.join(boxes)}: expected one share per box (got {_shown(raw)})")
    shares = []
    for m, box in zip(materials, boxes, strict=True):
        if m not in raw:
            raise InputError(f"{box} is missing: the line scene's materials are {', '.join(materials)}")
        shares.append(parse_float(box, raw[m], *MIX_SHARE_RANGE))
    total = math.fsum(shares)
    if abs(total - 1.0) > MIX_TOL:
        raise InputError(f"{', '.join(boxes)} must sum to 1 (they sum to {total:.9g})")
    return tuple(shares)


def parse_line_settings(
    *,
    scene: Any,
    n_robots: Any,
    models: list[Any],
    speed: Any,
    rate_per_s: Any,
    mix: Any,
    camera_at_m: Any,
    duration_s: Any,
    seed: Any,
    policy: Any,
    planner: Any,
    motion: Any,
    compare: Any,
    hindsight: Any,
    seeds: Any = "1",
    scenes: list[str],
    robots: list[str],
    materials: list[str],
    policies: tuple[str, ...] | list[str],
    motions: tuple[str, ...] | list[str],
) -> LineSettings:
    """Validate the line controls; the first bad value raises InputError naming its control."""
    name = parse_choice("Line scene", scene, scenes)
    n = parse_int("Robots", n_robots, *ROBOTS_RANGE)
    chosen = tuple(parse_choice(f"Robot {k + 1}", models[k], robots) for k in range(n))
    policy_name = parse_choice("Policy", policy, list(policies))
    layouts = [s for s in scenes if s != name]
    choices = comparison_choices(n, policies, layouts, policy=policy_name)
    versus = parse_choice("Compare with", compare, comparison_choices(ROBOTS_RANGE[1], policies, layouts))
    if versus == f"policy: {policy_name}":
        raise InputError(f"Compare with: the run already uses the {policy_name} policy; choose another")
    if versus not in choices:
        raise InputError(f"Compare with: {versus} needs more robots than the line's {n}")
    motion_name = parse_choice("Motion", motion, [OWN_MOTION, *motions])
    settings = LineSettings(
        scene=name,
        models=chosen,
        speed=parse_float("Line belt speed", speed, *LINE_SPEED_RANGE, unit="m/s"),
        rate_per_s=parse_float("Feed rate", rate_per_s, *FEED_RATE_RANGE, unit="cubes/s"),
        mix=parse_mix(mix, materials),
        camera_at_m=parse_float("Camera at", camera_at_m, *CAMERA_RANGE, unit="m"),
        duration_s=parse_float("Duration", duration_s, *DURATION_RANGE, unit="s"),
        seed=parse_int("Stream seed", seed, *SEED_RANGE),
        policy=policy_name,
        planner=parse_choice("Line planner", planner, PLANNER_NAMES),
        motion=None if motion_name == OWN_MOTION else motion_name,
        compare=versus,
        hindsight=bool(hindsight),
    )
    n_seeds = parse_int("Seeds", seeds, *SEEDS_RANGE)
    if settings.seed + n_seeds - 1 > SEED_RANGE[1]:
        raise InputError(
            f"Seeds: {n_seeds} seeds from {settings.seed} go past the last stream seed, {SEED_RANGE[1]}"
        )
    return replace(settings, seeds=n_seeds)
