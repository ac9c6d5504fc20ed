"""How the robots of a line share the stream: independent, zones (by material) or coordinated.

A policy answers one question, asked whenever a robot is free: which pick should it commit now? It
sees the cubes the camera has seen that nobody has claimed, and every robot's state. The line commits
only that first pick (rolling horizon) and claims its cube; the rest of the plan is thrown away.
- independent: the free robot runs its own planner on every unclaimed cube it can still meet (first come,
  first served: upstream robots see a cube first and take what they like).
- zones: a fixed split by material (each robot sorts its own materials, balanced by their share of the
  stream's cubes), the free robot runs its planner on those.
- coordinated: one planner assigns and orders the known cubes over all robots (app.planning.cell), each
  robot from its own state (a busy robot from when it will be free); the free robot commits its first pick.
With one robot every policy is its planner on every cube.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from app.planning import PlannerError, run_planner
from app.planning.problem import Pick, Problem
from app.world.scene import Scene

POLICIES = ("independent", "zones", "coordinated")
DEFAULT_POLICY = "coordinated"  # with several robots; one robot has no choice to make


@dataclass(frozen=True, kw_only=True)
class Decision:
    """The pick a policy chose for the free robot (None: nothing worth doing now), and what it cost."""

    pick: Pick | None
    fallback: bool  # exact was past its budget: ga planned instead


def material_split(scene: Scene) -> tuple[frozenset[str], ...]:
    """Materials per robot (scene order), balanced by each material's share of the cubes.

    Shares are the feed's mix plus the fixed cubes; the largest share goes first to the least loaded
    robot (ties: upstream, i.e. scene order). A robot left without a material shares the largest one.
    """
    n = len(scene.robots)
    share: dict[str, float] = {}
    if scene.feed is not None:
        share.update({m: s for m, s in scene.feed.mix.items() if s > 0})
    for c in scene.cubes:
        share[c.material] = share.get(c.material, 0.0) + 1e-6
    load = [0.0] * n
    owned: list[set[str]] = [set() for _ in range(n)]
    for m in sorted(share, key=lambda m: (-share[m], m)):
        r = min(range(n), key=lambda r: (load[r], r))
        owned[r].add(m)
        load[r] += share[m]
    biggest = max(share, key=lambda m: (share[m], m)) if share else None
    for r in range(n):
        if not owned[r] and biggest is not None:
            owned[r].add(biggest)
    return tuple(frozenset(o) for o in owned)


def plan_alone(view: Problem, planner: str, seed: int) -> Decision:
    """The free robot's own planner on its view; exact past its budget falls back to ga."""
    try:
        result = run_planner(view, planner, seed=seed)
        fallback = False
    except PlannerError:
        if planner != "exact":
            raise
        result, fallback = run_planner(view, "ga", seed=seed), True
    return Decision(pick=result.decoded.picks[0] if result.decoded.picks else None, fallback=fallback)


def plan_together(views: Sequence[Problem], robot: int, seed: int) -> Decision:
    """The coordinated planner over every robot's view (same cubes, each from its own state), with the
    line's preset (app.planning.cell.LINE_OPTIONS: a short search that keeps a replan near its budget)."""
    from app.planning.cell import LINE_OPTIONS, plan_cell

    plan = plan_cell(views, seed=seed, options=LINE_OPTIONS)
    picks = plan.decoded[robot].picks
    return Decision(pick=picks[0] if picks else None, fallback=False)


__all__ = ["DEFAULT_POLICY", "POLICIES", "Decision", "material_split", "plan_alone", "plan_together"]
