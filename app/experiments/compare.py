"""The paper's experiment done properly: every planner on many scenes, measured against the optimum.

The exact planner is the yardstick, but it refuses scenes past its size or work budget (PlannerError).
A refusal is a result, not a failure: that scene is marked refused for exact, the other planners are
still compared, and every ratio or share says over how many scenes it was computed.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from app.io.stats import ci95
from app.planning import PLANNER_NAMES, PlannerError, PlanResult, run_planner
from app.planning.problem import Problem, ProblemSettings
from app.world.scene import Scene

YARDSTICK = "exact"


@dataclass(frozen=True, kw_only=True)
class SceneResult:
    scene: Scene
    results: dict[str, PlanResult]
    refused: dict[str, str] = field(default_factory=dict)  # planner -> why it refused this scene

    @property
    def optimum(self) -> float | None:
        """The exact optimum of this scene, or None where exact refused it (or was not run)."""
        res = self.results.get(YARDSTICK)
        return None if res is None else res.value


@dataclass(frozen=True, kw_only=True)
class PlannerSummary:
    planner: str
    n: int  # scenes the planner answered (its mean and interval are over these)
    mean: float  # NaN when n == 0
    ci95: float  # half-width of the 95 % confidence interval of the mean (NaN below 2 scenes)
    n_ratio: int  # scenes where the planner and exact both answered (ratio and share are over these)
    mean_ratio: float  # mean of value / exact optimum (scenes with optimum 0 count as 1); NaN when n_ratio == 0
    share_optimal: float  # NaN when n_ratio == 0
    median_plan_time_s: float  # NaN when n == 0
    refused: int = 0  # scenes the planner refused


def run_comparison(
    scenes: Sequence[Scene],
    planners: Sequence[str] = PLANNER_NAMES,
    *,
    seed: int = 0,
    settings: ProblemSettings | None = None,
    on_scene: Callable[[int], None] | None = None,
) -> list[SceneResult]:
    """Run every planner on every scene, and exact as the yardstick wherever it can answer.

    Exact's refusals (PlannerError) are recorded per scene, whether it was asked for or is only the
    yardstick; any other planner's error stops the comparison. GA seeds are `seed + scene number`, so a
    run is reproducible. `settings` apply to every scene's problem.
    """
    names = list(dict.fromkeys([*planners, YARDSTICK]))
    out = []
    for n, scene in enumerate(scenes):
        problem = Problem(scene, settings=settings)
        results: dict[str, PlanResult] = {}
        refused: dict[str, str] = {}
        for p in names:
            try:
                results[p] = run_planner(problem, p, seed=seed + n)
            except PlannerError as exc:
                if p != YARDSTICK:
                    raise
                refused[p] = str(exc)
        out.append(SceneResult(scene=scene, results=results, refused=refused))
        if on_scene is not None:
            on_scene(n)
    return out


def summarise(results: Sequence[SceneResult], planners: Sequence[str]) -> list[PlannerSummary]:
    """Per planner: mean value with its 95 % interval, ratio to the optimum and share optimal."""
    rows = []
    for p in planners:
        answered = [r for r in results if p in r.results]
        values = [r.results[p].value for r in answered]
        pairs = [(r.results[p].value, r.optimum) for r in answered if r.optimum is not None]
        ratios = [v / o if o > 0 else 1.0 for v, o in pairs]
        n = len(values)
        half_width = ci95(values)
        rows.append(
            PlannerSummary(
                planner=p,
                n=n,
                mean=statistics.fmean(values) if n else math.nan,
                ci95=math.nan if half_width is None else half_width,
                n_ratio=len(pairs),
                mean_ratio=statistics.fmean(ratios) if ratios else math.nan,
                share_optimal=sum(v >= o - 1e-9 for v, o in pairs) / len(pairs) if pairs else math.nan,
                median_plan_time_s=statistics.median(r.results[p].plan_time_s for r in answered)
                if n
                else math.nan,
                refused=sum(p in r.refused for r in results),
            )
        )
    return rows
