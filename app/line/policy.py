"""How the robots of a line share the stream: independent, zones (by material) or coordinated.

A policy answers one question, asked whenever a robot is free: which pick should it commit now? It
sees the cubes the camera has seen that nobody has claimed, and every robot's state. The line commits
only that first pick (rolling horizon) and claims its cube.
- independent: the free robot runs its own planner on every unclaimed cube it can still meet (first come,
  first served: upstream robots see a cube first and take what they like).
- zones: a fixed split by material (each robot sorts its own materials, balanced by their share of the
  stream's cubes), the free robot runs its planner on those.
- coordinated: one planner assigns and orders the known cubes over all robots (app.planning.cell), each
  robot from its own state (a busy robot from when it will be free); the free robot commits its first pick,
  and the plan stands for the next free robot until the line does what it did not foresee (`Coordinated`).
With one robot every policy is its planner on every cube.

Each policy is a `Policy` made by name (`make_policy`), so the line's engine asks every policy the same
two things and holds no branch of its own per policy.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence, Set
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar, Protocol

from app.planning import PlannerError, run_planner
from app.planning.problem import Pick, Problem, Start
from app.world.scene import Cube, Scene

if TYPE_CHECKING:
    from app.planning.cell.plan import CellPlan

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
    planned: bool = True  # False: the pick of a plan that still stands (no replan was made for it)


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


@dataclass(frozen=True, kw_only=True)
class _Standing:
    """The last coordinated plan: its cubes, and per working robot (by `n`) its view, the ids of the cubes
    it picks in order, those picks, and the state (source, free time) the plan has it in before each pick
    and after the last."""

    cubes: frozenset[str]
    views: dict[int, Problem]
    ids: dict[int, tuple[str, ...]]
    picks: dict[int, tuple[Pick, ...]]
    states: dict[int, tuple[tuple[int, float], ...]]

    def done(self, n: int, known: Set[str]) -> int:
        """How many of robot n's picks are behind it: its leading cubes nobody plans on any more."""
        j, ids = 0, self.ids[n]
        while j < len(ids) and ids[j] not in known:
            j += 1
        return j


class Coordinated(Policy):
    """One plan of the known cubes over every robot still at work; the free robot commits its first pick.

    A plan is not thrown away after its first pick. While the line is as the plan foresaw (no cube new to
    it, every robot where and when the plan has it), the next free robot commits its own next pick of it:
    a replan would search the same question again. Otherwise (a cube seen, a pick the interlock
    delayed, a robot that waited) the replan starts from what is left of the plan and climbs (new cubes
    inserted, cubes moved between robots: `app.planning.cell.repair_cell`) instead of searching from the
    rule seeds; a full search runs for the first plan and after a zone held a pick.
    """

    name = "coordinated"

    def __init__(self, scene: Scene, planner: str) -> None:
        super().__init__(scene, planner)
        self._standing: _Standing | None = None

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
        known = set(turn.known)
        s = self._standing
        if s is not None and not all(r.n in s.views for r in working):
            s = None  # a robot at work the plan does not know (robots only ever leave the work): plan afresh
        done = {n: s.done(n, known) for n in s.ids} if s is not None else {}  # each robot's picks behind it
        if s is not None and not turn.set_aside and self._as_foreseen(s, turn, working, done, together):
            return self._hand_out(s, turn, done[turn.robot.n], planned=False)
        views = [
            r.problem.view(together, start=Start(source=r.source, t_free=max(turn.t, r.t_free))) for r in working
        ]
        if s is None or turn.set_aside:
            plan = plan_together(views, turn.seed)
        else:
            at = {c: i for i, c in enumerate(together)}
            left = [[at[c] for c in s.ids[r.n][done[r.n] :] if c in at] for r in working]
            plan = repair_together(views, left)
        ids, picks, states = {}, {}, {}
        for r, view, decoded in zip(working, views, plan.decoded, strict=True):
            ids[r.n] = tuple(view.cubes[p.cube].id for p in decoded.picks)
            picks[r.n] = decoded.picks
            states[r.n] = ((view.start.source, view.start.t_free),) + tuple(
                (int(view.cube_bin[p.cube]) + 1, p.t_finish) for p in decoded.picks
            )
        self._standing = _Standing(
            cubes=frozenset(together),
            views=dict(zip([r.n for r in working], views, strict=True)),
            ids=ids,
            picks=picks,
            states=states,
        )
        return self._hand_out(self._standing, turn, 0, planned=True)

    @staticmethod
    def _as_foreseen(
        s: _Standing, turn: Turn, working: Sequence[RobotState], done: dict[int, int], together: Sequence[str]
    ) -> bool:
        """Whether the line is as plan `s` foresaw: no cube new to it, every cube it still picks there to plan
        on, and every working robot where and when the plan has it (one with nothing more to do may have
        waited since)."""
        behind = {c for n, ids in s.ids.items() for c in ids[: done[n]]}
        for r in working:
            j = done[r.n]
            source, t_free = s.states[r.n][j]
            now = turn.t if r is turn.robot else r.t_free
            waited = j == len(s.ids[r.n]) and now > t_free
            if r.source != source or (now != t_free and not waited):
                return False
        # Cubes lost since were not in the plan and change nothing; a cube new to it does. A robot done
        # since must have been done with its part of the plan.
        at_work = {r.n for r in working}
        if any(done[n] < len(ids) for n, ids in s.ids.items() if n not in at_work):
            return False
        ahead = {c for ids in s.ids.values() for c in ids} - behind
        return ahead <= set(together) <= s.cubes - behind

    @staticmethod
    def _hand_out(s: _Standing, turn: Turn, j: int, *, planned: bool) -> Decision:
        """The free robot's pick `j` of plan `s` (None: the plan has nothing more for it), on a view that
        starts where and when the robot is: a pick a held zone delays is decoded again from that start."""
        n = turn.robot.n
        view, here = s.views[n], Start(source=turn.robot.source, t_free=turn.t)
        if view.start != here:
            view = view.restarted(here)
        pick = s.picks[n][j] if j < len(s.picks[n]) else None
        return Decision(pick=pick, view=view, fallback=False, planned=planned)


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


def plan_together(views: Sequence[Problem], seed: int) -> CellPlan:
    """The coordinated planner over every robot's view (same cubes, each from its own state), with the
    line's preset (app.planning.cell.LINE_OPTIONS: a short search that keeps a replan near its budget)."""
    from app.planning.cell import LINE_OPTIONS, plan_cell

    return plan_cell(views, seed=seed, options=LINE_OPTIONS)


def repair_together(views: Sequence[Problem], orders: Sequence[Sequence[int]]) -> CellPlan:
    """The coordinated plan over every robot's view climbed from `orders` (what is left of the plan that
    stood, in the views' cube indices): the line's replan after an event the plan did not foresee."""
    from app.planning.cell import repair_cell

    return repair_cell(views, orders)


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
    "repair_together",
]
