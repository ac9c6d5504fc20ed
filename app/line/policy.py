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

Each policy is a `Policy` made by name (`make_policy`), so the line's engine asks every policy the same
two things and holds no branch of its own per policy.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence, Set
from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

from app.planning import PlannerError, run_planner
from app.planning.problem import Pick, Problem, Start
from app.world.scene import Cube, Scene

DEFAULT_POLICY = "coordinated"  # with several robots; one robot has no choice to make
COORDINATED_CUBES = 40  # the coordinated planner plans over at most this many cubes, those that leave first


class RobotState(Protocol):
    """What a policy reads of a robot in the run: its problem (every cube seen), where and when it is free."""

    n: int  # its place in the scene's robots
    problem: Problem
    source: int  # where it is: HOME or 1 + the bin it dropped into
    t_free: float  # s
    done: bool  # it has nothing more to do in this run


@dataclass(frozen=True, kw_only=True)
class Turn:
    """One question to a policy: `robot` is free at `t`; which pick should it commit now?"""

    robot: RobotState
    robots: Sequence[RobotState]  # every robot of the line, the free one included, in scene order
    t: float  # s: the free robot's t_free
    cubes: Sequence[str]  # cube ids the free robot may plan on: seen, unclaimed, still within its reach, its own
    known: Sequence[str]  # every cube id seen and unclaimed (including those out of the free robot's reach)
    set_aside: Set[str]  # cubes of this turn whose pick found a zone held: plan without them
    seed: int  # the planner's seed for this replan


@dataclass(frozen=True, kw_only=True)
class Decision:
    """The pick a policy chose for the free robot (None: nothing worth doing now), and what it cost."""

    pick: Pick | None
    view: Problem  # the free robot's problem the pick was planned on: its cube is view.cubes[pick.cube]
    fallback: bool  # exact was past its budget: ga planned instead


class Policy(ABC):
    """One way of sharing the stream, for one run: which cubes a robot may take, and its next pick."""

    name: ClassVar[str]

    def __init__(self, scene: Scene, planner: str) -> None:
        self.scene, self.planner = scene, planner

    def may_take(self, robot: int, cube: Cube) -> bool:
        """Whether robot number `robot` (scene order) may sort `cube` at all."""
        return True

    @abstractmethod
    def decide(self, turn: Turn) -> Decision:
        """The free robot's next pick, planned on `turn.cubes` (never empty)."""


class Independent(Policy):
    """The free robot's own planner on every cube it may take and can still meet."""

    name = "independent"

    def decide(self, turn: Turn) -> Decision:
        me = turn.robot
        view = me.problem.view(turn.cubes, start=Start(source=me.source, t_free=turn.t))
        return plan_alone(view, self.planner, turn.seed)


class Zones(Independent):
    """Independent, each robot on its own materials (`material_split`)."""

    name = "zones"

    def __init__(self, scene: Scene, planner: str) -> None:
        super().__init__(scene, planner)
        self.materials = material_split(scene)

    def may_take(self, robot: int, cube: Cube) -> bool:
        return cube.material in self.materials[robot]


class Coordinated(Policy):
    """One plan of the known cubes over every robot still at work; the free robot commits its first pick."""

    name = "coordinated"

    def decide(self, turn: Turn) -> Decision:
        # The cubes that leave first: a replan's cost grows with its cubes, and those that leave last
        # are planned again at the next replan anyway.
        together = [c for c in turn.known if c not in turn.set_aside]
        if len(together) > COORDINATED_CUBES:
            leaves = {c: max(r.problem.last_depart_of(c) for r in turn.robots) for c in together}
            keep = set(sorted(together, key=lambda c: (leaves[c], c))[:COORDINATED_CUBES])
            together = [c for c in together if c in keep]
        # Every robot still at work, each from its own state (a busy one from when it is free).
        working = [r for r in turn.robots if not r.done]
        views = [
            r.problem.view(together, start=Start(source=r.source, t_free=max(turn.t, r.t_free))) for r in working
        ]
        return plan_together(views, working.index(turn.robot), turn.seed)


POLICY_TYPES: dict[str, type[Policy]] = {p.name: p for p in (Independent, Zones, Coordinated)}
POLICIES = tuple(POLICY_TYPES)  # ("independent", "zones", "coordinated")


def make_policy(name: str, scene: Scene, planner: str) -> Policy:
    """The policy `name` for one run of `scene` with `planner` (PlannerError for an unknown name)."""
    if name not in POLICY_TYPES:
        raise PlannerError(f"unknown policy {name!r} (known: {', '.join(POLICIES)})")
    return POLICY_TYPES[name](scene, planner)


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
    """The free robot's own planner on its view; exact past its budget falls back to ga. The ga plans with
    the line's preset (app.planning.ga.LINE_OPTIONS: a search sized for a replan's budget)."""
    fallback = False
    if planner != "ga":
        try:
            picks = run_planner(view, planner, seed=seed).decoded.picks
        except PlannerError:
            if planner != "exact":
                raise
            fallback = True
    if planner == "ga" or fallback:
        from app.planning.ga import LINE_OPTIONS, ga

        order, _ = ga(view, replace(LINE_OPTIONS, seed=seed))
        picks = view.decode(order).picks
    return Decision(pick=picks[0] if picks else None, view=view, fallback=fallback)


def plan_together(views: Sequence[Problem], robot: int, seed: int) -> Decision:
    """The coordinated planner over every robot's view (same cubes, each from its own state), with the
    line's preset (app.planning.cell.LINE_OPTIONS: a short search that keeps a replan near its budget)."""
    from app.planning.cell import LINE_OPTIONS, plan_cell

    plan = plan_cell(views, seed=seed, options=LINE_OPTIONS)
    picks = plan.decoded[robot].picks
    return Decision(pick=picks[0] if picks else None, view=views[robot], fallback=False)


__all__ = [
    "COORDINATED_CUBES",
    "DEFAULT_POLICY",
    "POLICIES",
    "POLICY_TYPES",
    "Coordinated",
    "Decision",
    "Independent",
    "Policy",
    "RobotState",
    "Turn",
    "Zones",
    "make_policy",
    "material_split",
    "plan_alone",
    "plan_together",
]
