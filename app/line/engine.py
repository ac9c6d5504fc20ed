"""The sorting line: a deterministic discrete-event run of one to four robots on a fed, camera-watched belt.

Whenever a robot is free it plans on the cubes the camera has seen that are neither claimed nor lost,
from its real state (the bin it is at, the time it is free), by the line's policy (app.line.policy), and
commits only the first pick (rolling horizon); committing claims the cube for good, before the descent
starts, so no other robot plans on it again. If that pick would leave no earlier than the next cube is
seen, the robot waits for the sighting and replans instead: leaving later is still possible then, so
waiting never loses the option. Where two robots reach the same stretch of belt, a pick may not hold that
shared zone while another robot's pick holds it (app.line.interlock). Feeding stops at the run's duration (or
after `count` cubes) and the run drains until every fed cube is sorted or lost.

Why a plain loop and not SimPy: the only events are "a robot is free" (the earliest of at most four
numbers) and "a cube is seen" (a sorted list known in advance), so the next event is a min over five
numbers and no heap or process library is needed. Measured on scenes/line.json (600 s, ga, 2-core
machine): the loop's own bookkeeping is under 2 % of the run's wall time; the planner and the per-cube
tables take the rest, so no event library could make a run measurably faster.

Results do not depend on the machine's speed: planners stop on generations or expansions, never on
the clock; the wall time of every replan is only measured (time.perf_counter) and reported.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.errors import Argument, SceneError
from app.line.faults import LineFaults
from app.line.interlock import (
    Hold,
    Zone,
    free_from,
    pick_sweep,
    reach_poses,
    reach_stretch,
    shared_zones,
    zones_of_pick,
)
from app.line.policy import DEFAULT_POLICY, POLICIES, Turn, make_policy
from app.line.vision import PurityLedger, Sighting, expected_penalty_if_wrong, grip_holds, pick_value, sight
from app.planning import PLANNER_NAMES, PlannerError
from app.planning.problem import HOME, Pick, Problem, ProblemSettings
from app.planning.schedule import Simulation, simulate
from app.programs.compile import compile_program
from app.programs.format import CELL_FORMAT, Program
from app.world.feed import arrival_time, cube_dict, detect_time, stream
from app.world.scene import Cube, Scene

LINE_TRAJECTORY_DT = 0.02  # s: a 10-minute run's program stays a few MB (README, "The line")
PROGRAM_MAX_SAMPLES = 1_000_000  # sortcell.program/1 holds at most this many trajectory samples
MAX_DURATION_S = 86_400.0  # a day: a longer run is a mistake, not a question
MAX_COUNT = 100_000
SEED_MODULUS = 2**63  # planner seeds are seed + replan number, kept within what a seed may be
ZONE_RETRIES = 4  # a pick delayed for a held zone is re-timed at most this often before its cube is set aside
NEAR_M = 0.2  # m: a bin farther than this from every link origin an arm reaches is out of its way

# on_progress(cubes with an outcome, cubes fed so far, simulated time s)
LineProgress = Callable[[int, int, float], None]

# Why a cube was lost (CubeOutcome.lost_because; docs/line.md, "Why a cube was lost"). `never-seen` comes from a
# blind camera and `robot-stopped` from a robot stop (the scene's faults: app.line.faults); `not-worth-it` and
# `failed-grip` come with the camera's and the gripper's errors (`camera.detection`, `grip.success`).
LOSS_REASONS = (
    "never-seen",
    "out-of-reach",
    "no-time",
    "zone-wait",
    "not-worth-it",
    "abandoned",
    "failed-grip",
    "robot-stopped",
)


@dataclass(frozen=True, kw_only=True)
class CubeOutcome:
    """What became of one fed cube. Times in s from the start of the run."""

    id: str
    material: str
    value: float
    t_arrive: float  # its centre passes the belt start
    t_detect: float  # the camera sees it: from then on the planner knows it
    outcome: str  # "sorted" (its own material's bin), "missorted" (the bin of the label it was seen as) or "lost"
    robot: str | None  # who binned it
    t_grip: float | None
    t_busy_s: float  # moving and gripping for its pick (waiting at a pose excluded); 0 when lost
    t_release: float | None
    t_outcome: float  # when its outcome was decided: its release, or the last moment it could have been met
    lost_because: str | None = None  # one of LOSS_REASONS when lost; None when sorted
    # What the camera said (app.line.vision) and what the grips did; a perfect camera: the truth, error 0.
    seen_as: str | None = None  # the label it was seen with; None: never seen
    confidence: float | None = None  # the detection's calibrated score; None: never seen
    seen_error_m: float | None = None  # m: seen centre to true centre, horizontal; None: never seen
    bin: str | None = None  # the material of the bin it landed in; None when lost
    penalty: float = 0.0  # the missort penalty when missorted; else 0
    grip_attempts: int = 0  # grips tried on it, failed ones included
    failed_by: tuple[str, ...] = ()  # the robots whose grip on it failed, in order
    # Aligned with failed_by: each failed pick's moving and gripping time (s) and when its empty release was.
    failed_busy_s: tuple[float, ...] = ()
    failed_t_release: tuple[float, ...] = ()


@dataclass(frozen=True, kw_only=True)
class RobotRun:
    """One robot's committed picks in a run: cube ids in pick order, when each was decided and over."""

    id: str
    model: str
    motion: str  # the profile that timed its moves: the one asked for, or its model's own (app.world.motion)
    order: tuple[str, ...]
    starts: tuple[float, ...]  # s: the pick starts no earlier (decided then, or delayed for a held zone)
    finishes: tuple[float, ...]  # s: the arm is free again
    grid_dt: float  # s: the planning grid of its problem
    # Aligned with `order`, for the robot's timeline (app.line.timeline): when each pick was committed, and
    # the start it had before the interlock delayed it (equal to its start when it was not delayed).
    decided: tuple[float, ...]  # s
    undelayed: tuple[float, ...]  # s
    stopped: tuple[tuple[float, float], ...] = ()  # s: the spans a robot stop held it (from, to), in order
    failed: tuple[str, ...] = ()  # the cubes of `order` whose grip failed (the cup opened empty at the bin)
    # Aligned with `order`: each pick's contact and release (s) and its moving and gripping time (s), failed
    # picks included (a cube's CubeOutcome holds only the pick that binned it).
    t_grips: tuple[float, ...] = ()
    t_releases: tuple[float, ...] = ()
    busy_s: tuple[float, ...] = ()


@dataclass(frozen=True, kw_only=True)
class LineRun:
    """One run of the line. `scene` holds every fed cube as a batch (sortcell.scene/2, no feed) and every
    robot, so that each robot's program and the hindsight optimum can be built from it."""

    scene: Scene
    planner: str
    policy: str
    seed: int
    duration_s: float | None
    count: int | None
    cubes: tuple[CubeOutcome, ...]  # every fed cube, in order of arrival
    robots: tuple[RobotRun, ...]  # in the scene's order (upstream first in our scenes)
    order: tuple[str, ...]  # every committed cube id, in the order the picks were decided
    starts: tuple[float, ...]  # s: aligned with `order`
    finishes: tuple[float, ...]  # s: aligned with `order`
    replan_ms: tuple[float, ...]  # wall time of every replan
    replan_cubes: tuple[int, ...]  # cubes each replan planned over (all robots' under coordinated)
    plans_kept: int  # decisions a plan that still stood answered, without a replan (coordinated)
    fallbacks: int  # exact past its budget: planned by ga instead
    sim_s: float  # the last outcome is decided and every arm is free
    wall_s: float
    settings: ProblemSettings
    drop_size: float  # m: the drop poses of the run's problems clear cubes of this size
    peak_rows: int  # most cubes whose tables one robot's problem held at once (memory stays flat)
    paths_cached: int  # paths whose IK the problems cached at the end (bounded by the feed's paths)
    zones: tuple[Zone, ...] = ()  # stretches of belt two robots share, one at a time
    zone_waits: int = 0  # picks delayed, or cubes set aside, because another robot held a zone
    source_scene: Scene  # the scene run_line was given (its `data`: the effective scene, overrides applied)
    faults: LineFaults  # the scene's faults on the running time; every time here is running time (to_real)
    warmup_s: float | None  # s: the feed has reached the last robot (feed_reaches_last_robot_s); None: batch
    sightings: Mapping[str, Sighting]  # what the camera said of each fed cube (app.line.vision), by id

    @property
    def value(self) -> float:
        """The value sorted into right bins."""
        return float(sum(c.value for c in self.cubes if c.outcome == "sorted"))

    @property
    def net_value(self) -> float:
        """The value sorted into right bins less the penalties of the missorted cubes."""
        return self.value - float(sum(c.penalty for c in self.cubes))

    def robot_run(self, robot_id: str) -> RobotRun:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise SceneError(f"no robot {robot_id!r} in this run (robots: {', '.join(r.id for r in self.robots)})")

    def clairvoyant_problem(self, robot_id: str) -> Problem:
        """One robot's problem over the run's cubes, all known at t = 0, from home at 0, same grid and drops:
        the truth (the hindsight bound's and the exact yardstick's)."""
        scene = self.scene.for_robot(robot_id)
        return Problem(scene, settings=self.settings, cubes=self.scene.cubes, drop_size=self.drop_size)

    def seen_cubes(self) -> tuple[Cube, ...]:
        """The run's cubes as the camera saw them (label and centre; the truth for a cube it never saw)."""
        out = []
        for c in self.scene.cubes:
            seen = self.sightings.get(c.id)
            out.append(seen.cube if seen is not None and seen.cube is not None else c)
        return tuple(out)

    def seen_problem(self, robot_id: str) -> Problem:
        """`clairvoyant_problem` over the cubes as the camera saw them: the tables the robot's picks were made on,
        so its program goes to the seen centres and drops each cube in the bin of its seen label."""
        scene = self.scene.for_robot(robot_id)
        return Problem(scene, settings=self.settings, cubes=self.seen_cubes(), drop_size=self.drop_size)


class _Arm:
    """A robot's state in the run: its problem (growing with what the camera sees), where and when it is free."""

    def __init__(self, n: int, robot_id: str, model: str, problem: Problem) -> None:
        self.n, self.id, self.model, self.problem = n, robot_id, model, problem
        self.t_free, self.source, self.done = 0.0, HOME, False
        self.order: list[str] = []
        self.starts: list[float] = []
        self.finishes: list[float] = []
        self.decided: list[float] = []
        self.undelayed: list[float] = []
        self.policy_start = 0.0  # s: the start the policy gave the pick being decided, before any zone delay
        # The spans in which it had no pick to make (waiting for an event, or done: to inf), in order: from,
        # to (s) and where it stood (its source)
        self.idle_from: list[float] = []
        self.idle_to: list[float] = []
        self.idle_source: list[int] = []
        self.stopped: list[tuple[float, float]] = []  # s: the spans a robot stop held it (from, to)
        self.failed: list[str] = []  # the cubes whose grip failed (it never tries them again)
        self.t_grips: list[float] = []
        self.t_releases: list[float] = []
        self.busy_s: list[float] = []
        self.cup_diameter_m = problem.robot.cup_diameter_m

    def last_depart(self, cid: str) -> float:
        return self.problem.last_depart_of(cid)

    def stand(self, t: float, until: float) -> None:
        """A robot stop holds the arm, free at `t`, until `until` (s)."""
        self.stopped.append((t, until))
        self.t_free = until

    def idle_until(self, t: float, until: float) -> None:
        """The arm, free at `t` where it stands, has no pick to make until `until` (inf: it is done)."""
        if self.idle_to and self.idle_to[-1] == t and self.idle_source[-1] == self.source:
            self.idle_to[-1] = until  # one span, however many events it waited through
        else:
            self.idle_from.append(t)
            self.idle_to.append(until)
            self.idle_source.append(self.source)

    def idle_while_meetable(self, cid: str, seen: float) -> bool:
        """Whether the arm had no pick to make at some moment after `seen` (s) from which it could still have
        left for cube `cid`, from where it stood then."""
        last = self.last_depart(cid)  # from any source: no later span can do
        j = bisect.bisect_right(self.idle_to, seen)  # the first span that ends after the sighting (in order)
        while j < len(self.idle_from) and max(self.idle_from[j], seen) <= last:
            if max(self.idle_from[j], seen) <= self.problem.last_depart_from(cid, self.idle_source[j]):
                return True
            j += 1
        return False


def run_line(
    scene: Scene,
    *,
    planner: str = "ga",
    policy: str | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    count: int | None = None,
    settings: ProblemSettings | None = None,
    on_progress: LineProgress | None = None,
) -> LineRun:
    """Run the line: the feed of `scene` (seed: default feed.seed) until `duration_s` or `count` cubes,
    plus the scene's fixed cubes, planned by `policy` (default: coordinated with several robots) and
    `planner` on what the camera has seen; then drain."""
    wall0 = time.perf_counter()
    policy, run_seed = _check_run(scene, planner, policy, seed, duration_s, count)
    line = _Line(scene, planner, policy, run_seed, duration_s, count, settings or ProblemSettings())
    # One event per turn: the robot free soonest (ties: upstream) is free at t.
    while (arm := line.free_soonest()) is not None:
        t = arm.t_free
        line.see(t)
        line.peak_rows = max(line.peak_rows, arm.problem.held()[0])
        line.lose_unreachable()
        if on_progress is not None:
            on_progress(len(line.outcomes), line.n_seen, t)
        if (until := line.faults.stop_at(arm.n, t)) is not None and until > t:
            arm.stand(t, until)  # a robot stop: it starts nothing until the stop is over
            continue
        t_next_seen = line.next_sighting()
        chosen = line.decide(arm, t)
        stop = line.faults.next_stop(arm.n, t)
        if chosen is None:
            line.wait(arm, t, t_next_seen, stop)
        elif stop is not None and chosen[1].t_start >= stop:
            arm.t_free = stop  # the pick would start once the robot stands: it stands first
        elif t_next_seen is not None and t < t_next_seen <= chosen[1].depart:
            arm.t_free = t_next_seen  # the arm could still leave then: see the next cube first
        else:
            line.commit(arm, *chosen, t)
    line.drain()
    if on_progress is not None:
        on_progress(len(line.outcomes), len(line.fed), max(a.t_free for a in line.arms))
    return line.result(wall0)


def _check_run(
    scene: Scene, planner: str, policy: str | None, seed: int | None, duration_s: float | None, count: int | None
) -> tuple[str, int]:
    """The run's policy (one robot: independent) and seed, refusing arguments a run cannot take."""
    if planner not in PLANNER_NAMES:
        raise PlannerError(f"unknown planner {planner!r} (known: {', '.join(PLANNER_NAMES)})")
    several = len(scene.robots) > 1
    policy = policy if policy is not None else (DEFAULT_POLICY if several else "independent")
    if policy not in POLICIES:
        raise PlannerError(f"unknown policy {policy!r} (known: {', '.join(POLICIES)})")
    if not several:
        policy = "independent"  # one robot: every policy is its planner on every cube
    check_run_limits(duration_s=duration_s, count=count)
    if scene.feed is not None and duration_s is None and count is None:
        raise SceneError("a line run needs a duration or a count (the feed never ends by itself)")
    run_seed = int(seed if seed is not None else (scene.feed.seed if scene.feed is not None else 0))
    check_run_limits(seed=run_seed)
    return policy, run_seed


def check_run_limits(
    *, duration_s: float | None = None, count: int | None = None, seed: int | None = None
) -> None:
    """Refuse a feed duration, cube count or stream seed that no line run takes; needs no scene, so a front
    end can ask before it reads any file."""
    if duration_s is not None and not (0 < float(duration_s) <= MAX_DURATION_S):
        raise SceneError(
            Argument("duration"), f": must be more than 0 and at most {MAX_DURATION_S:,.0f} s, got {duration_s:g}"
        )
    whole = isinstance(count, int) and not isinstance(count, bool)
    if count is not None and not (whole and 1 <= count <= MAX_COUNT):
        raise SceneError(Argument("count"), f": must be from 1 to {MAX_COUNT:,} cubes, got {count!r}")
    if seed is not None and seed < 0:
        raise SceneError(Argument("seed"), f": must be 0 or more, got {seed}")
    if seed is not None and seed >= SEED_MODULUS:
        raise SceneError(Argument("seed"), f": must be at most 2^63 - 1, got {seed}")


def check_program_fits(
    scene: Scene, *, seed: int | None = None, duration_s: float | None = None, count: int | None = None
) -> None:
    """Refuse, before the run, a feed too long for the run's programs (`line -o`): a working robot's program
    spans the feed, and sortcell.program/1 holds at most PROGRAM_MAX_SAMPLES samples of LINE_TRAJECTORY_DT
    (20,000 s). The feed's length is `duration_s`, or the arrival of the count-th cube of the stream."""
    limit = (PROGRAM_MAX_SAMPLES - 1) * LINE_TRAJECTORY_DT
    feed_s, by = (float(duration_s), Argument("duration")) if duration_s is not None else (0.0, Argument("count"))
    if duration_s is None and count is not None and scene.feed is not None:
        from app.world.grid import grid_dt_for
        from app.world.robot import load_robot

        grid_dt = min(grid_dt_for(load_robot(r.model)) for r in scene.robots)
        fed = stream(scene, seed=seed, count=count, grid_dt=grid_dt)
        feed_s = arrival_time(scene, fed[-1]) if fed else 0.0
    if feed_s > limit:
        holds = f"{PROGRAM_MAX_SAMPLES:,} samples of {LINE_TRAJECTORY_DT:g} s ({limit:,.0f} s)"
        raise SceneError(
            Argument("output"), f": a feed of {feed_s:,.0f} s (", by, ") does not fit one sortcell.program/1, "
            f"which holds at most {holds}: feed less, or leave out ", Argument("output"),
        )  # fmt: skip


class _Line:
    """One run between events: the arms, the cubes fed and seen, their outcomes, the claims and the holds.

    run_line drives it one event at a time; each step below is one part of handling an event.
    """

    def __init__(
        self,
        scene: Scene,
        planner: str,
        policy: str,
        seed: int,
        duration_s: float | None,
        count: int | None,
        settings: ProblemSettings,
    ) -> None:
        self.scene, self.planner, self.seed, self.settings = scene, planner, seed, settings
        self.duration_s, self.count = duration_s, count
        self.drop_size = drop_size = scene.max_cube_size
        self.arms: list[_Arm] = []
        for n, r in enumerate(scene.robots):
            problem = Problem(scene.for_robot(r.id), settings=settings, cubes=(), drop_size=drop_size)
            self.arms.append(_Arm(n, r.id, r.model, problem))
        grid_dt = min(a.problem.dt for a in self.arms)  # the stream's arrivals fall on every robot's finest grid
        self.fed = fed = _fed_cubes(scene, grid_dt, seed, duration_s, count)
        probed: list[Problem] = []
        stretches = _check_reach(scene, settings, drop_size, probed)
        self.warmup_s = feed_reaches_last_robot_s(scene, probed)
        self.zones = shared_zones(stretches) if len(scene.robots) > 1 else ()
        self.policy = make_policy(policy, scene, planner)
        self.t_arrive = [arrival_time(scene, c) for c in fed]
        t_cross = [detect_time(scene, c) for c in fed]  # its centre crosses the camera's line
        latency = scene.detection.latency_s
        self.t_detect = t_detect = [t + latency for t in t_cross]  # the planner learns of it
        self.faults = faults = LineFaults.of(scene)
        self.passed_order = sorted(range(len(fed)), key=lambda i: (t_cross[i], i))  # past the camera's line
        # What the camera said of each cube (app.line.vision): drawn from the seed and the cube alone.
        self.sightings: dict[str, Sighting] = {c.id: sight(scene, c, seed) for c in fed}
        self.picking = scene.picking
        self.penalty_if_wrong = expected_penalty_if_wrong(scene)
        self.ledger = PurityLedger()
        self.seen_order = [
            i for i in self.passed_order
            if not faults.blind_at(t_cross[i]) and self.sightings[fed[i].id].seen_as is not None
        ]  # fmt: skip
        # cube id -> its failed picks, in order: (robot, moving and gripping s, empty release s)
        self.failed_picks: dict[str, list[tuple[str, float, float]]] = {}
        self.returning: list[tuple[float, str]] = []  # (when the line learns the grip failed, cube id), in order
        self.not_worth: set[str] = set()  # cubes expected picking passed over (value <= 0, a bin's purity)
        self.index = {c.id: i for i, c in enumerate(fed)}
        self.outcomes: dict[str, CubeOutcome] = {}
        self.known: list[str] = []  # seen, neither claimed nor lost
        self.n_seen = 0  # cubes seen so far: the first n_seen of seen_order
        self.order: list[str] = []
        self.starts: list[float] = []
        self.finishes: list[float] = []
        self.replan_ms: list[float] = []
        self.replan_cubes: list[int] = []
        self.plans_kept = 0  # decisions a standing plan answered without a replan
        self.holds: list[Hold] = []
        self.fallbacks = self.zone_waits = self.peak_rows = 0
        # Why a cube is lost (loss_reason), kept only while it is known: those the interlock set aside at least
        # once (the arms keep when they had nothing committed).
        self.zone_set_aside: set[str] = set()
        seen = set(self.seen_order)
        for i in self.passed_order:
            if i not in seen:  # it passed the camera's line while the camera was blind, or the camera missed it
                self.lost(fed[i].id, t_detect[i], "never-seen")

    # ------------------------------------------------------------------------------- feeding and seeing
    def free_soonest(self) -> _Arm | None:
        """The robot at work that is free first (ties: upstream); None when every robot is done."""
        active = [a for a in self.arms if not a.done]
        return min(active, key=lambda a: (a.t_free, a.n)) if active else None

    def see(self, t: float) -> None:
        """Every cube the camera has seen by `t` joins every robot's problem, as the camera saw it (its label, its
        centre), and the known cubes; so does every cube whose failed grip the line has learnt of by `t`."""
        while self.n_seen < len(self.seen_order) and self.t_detect[self.seen_order[self.n_seen]] <= t:
            c = self.fed[self.seen_order[self.n_seen]]
            seen = self.sightings[c.id]
            assert seen.cube is not None
            for a in self.arms:
                a.problem.add([seen.cube], values=[self.value_to(a, seen)])
            self.policy.seen(seen.cube)  # a rule that assigns at sighting (share, skip) hears of it now
            self.known.append(c.id)
            self.n_seen += 1
        while self.returning and self.returning[0][0] <= t:
            self.known.append(self.returning.pop(0)[1])  # still on the belt: others may take it

    def value_to(self, arm: _Arm, seen: Sighting) -> float:
        """What a pick of the seen cube is worth to `arm`'s planner: its label's value (naive picking), or its
        expected net value times the chance that the robot's grip holds (expected picking)."""
        value = pick_value(self.scene, seen, self.picking, self.penalty_if_wrong)
        if self.picking == "naive" or seen.seen_as is None or value <= 0:
            return value
        return value * self.scene.grip_success(arm.id, seen.seen_as)

    def worth_picking(self, cid: str) -> bool:
        """Whether expected picking takes the cube now: worth more than nothing, and its label's bins keep their
        purity target with it (a cube passed over is remembered: `not-worth-it` if it is lost)."""
        if self.picking == "naive":
            return True
        seen = self.sightings[cid]
        assert seen.seen_as is not None and seen.confidence is not None
        ok = pick_value(self.scene, seen, self.picking, self.penalty_if_wrong) > 0 and self.ledger.admits(
            seen.seen_as, seen.confidence, self.scene.purity_target(seen.seen_as)
        )
        if ok:
            self.not_worth.discard(cid)
        else:
            self.not_worth.add(cid)
        return ok

    def seen_cube(self, cid: str) -> Cube:
        """A known cube as the camera saw it (its label and centre)."""
        seen = self.sightings[cid].cube
        assert seen is not None, f"{cid} was never seen"
        return seen

    def next_sighting(self) -> float | None:
        """s: when the camera sees its next cube, or the line learns of a failed grip; None: neither is to come."""
        times = [self.t_detect[self.seen_order[self.n_seen]]] if self.n_seen < len(self.seen_order) else []
        if self.returning:
            times.append(self.returning[0][0])
        return min(times) if times else None

    def lose_unreachable(self) -> None:
        """A cube no robot can still leave for (each from when it is free) can no longer be met: lost."""
        arms = self.arms
        gone = [cid for cid in self.known if all(a.done or a.last_depart(cid) < a.t_free for a in arms)]
        for cid in gone:
            self.lost(cid, max(self.t_detect[self.index[cid]], max(a.last_depart(cid) for a in arms)))
        if gone:
            self.forget(gone)

    def drain(self) -> None:
        """Every robot is done: what is still known was met by nobody, and is lost."""
        t_end = max(a.t_free for a in self.arms)
        self.known += [cid for _, cid in self.returning]
        self.returning.clear()
        for cid in self.known:
            self.lost(cid, max(self.t_detect[self.index[cid]], t_end))
        self.forget(list(self.known))

    def lost(self, cid: str, when: float, reason: str | None = None) -> None:
        i = self.index[cid]
        c = self.fed[i]
        seen = self.sightings[cid] if reason != "never-seen" else Sighting(
            seen_as=None, confidence=None, cube=None, error_m=None
        )  # fmt: skip
        self.outcomes[cid] = CubeOutcome(
            id=cid, material=c.material, value=float(self.scene.value_of(c)), t_arrive=self.t_arrive[i],
            t_detect=self.t_detect[i], outcome="lost", robot=None, t_grip=None, t_busy_s=0.0, t_release=None,
            t_outcome=when, lost_because=reason or self.loss_reason(cid), seen_as=seen.seen_as,
            confidence=seen.confidence, seen_error_m=seen.error_m, **self.failures(cid, binned=False),
        )  # fmt: skip

    def failures(self, cid: str, *, binned: bool) -> dict[str, Any]:
        """A cube's CubeOutcome fields of its grip attempts (`binned`: the last one held)."""
        tried = self.failed_picks.get(cid, [])
        return {
            "grip_attempts": len(tried) + binned,
            "failed_by": tuple(r for r, _, _ in tried),
            "failed_busy_s": tuple(b for _, b, _ in tried),
            "failed_t_release": tuple(t for _, _, t in tried),
        }

    def loss_reason(self, cid: str) -> str:
        """Why a known cube is lost, first of: a robot's grip on it failed and no robot took it after
        (`failed-grip`); expected picking passed it over (`not-worth-it`); the interlock set it aside
        (`zone-wait`); no robot that may take it could still meet it once it was seen (`out-of-reach`); such a
        robot had no pick to make at some moment from which it could still have left for it (`abandoned`: the
        policy's choice, not the line's capacity); such a robot stood for a robot stop while it could still
        have left for it (`robot-stopped`); else every such robot was busy with other picks until it was gone
        (`no-time`)."""
        if cid in self.failed_picks:
            return "failed-grip"
        if cid in self.not_worth:
            return "not-worth-it"
        if cid in self.zone_set_aside:
            return "zone-wait"
        seen, cube = self.t_detect[self.index[cid]], self.seen_cube(cid)
        may_take = self.policy.may_take
        meet = [a for a in self.arms if may_take(a.n, cube) and a.last_depart(cid) >= seen]
        if not meet:
            return "out-of-reach"
        if any(a.idle_while_meetable(cid, seen) for a in meet):
            return "abandoned"
        if any(self.faults.stopped_while(a.n, seen, a.last_depart(cid)) for a in meet):
            return "robot-stopped"
        return "no-time"

    def forget(self, cids: list[str]) -> None:
        """Cubes claimed or lost: no robot plans on them again."""
        gone = set(cids)
        self.known = [cid for cid in self.known if cid not in gone]
        self.zone_set_aside -= gone
        self.not_worth -= gone
        for a in self.arms:
            a.problem.drop(cids)

    # ------------------------------------------------------------------------------------- deciding
    def decide(self, arm: _Arm, t: float) -> tuple[Problem, Pick] | None:
        """The pick `arm`, free at `t`, should commit (with the problem it indexes), by the policy and clear
        of every zone another robot holds; None if there is nothing it can do now.

        A cube whose pick still meets a held zone after ZONE_RETRIES re-timings is set aside and the
        policy asked again without it.
        """
        may_take = self.policy.may_take
        known = [cid for cid in self.known if self.worth_picking(cid)]  # what the policy may plan on
        # A rule decides on the cube as the camera saw it (its lane by the seen centre, ...): it knows no better.
        mine = [cid for cid in known if arm.last_depart(cid) >= t and may_take(arm.n, self.seen_cube(cid))]
        set_aside: set[str] = set()
        while True:
            cands = [cid for cid in mine if cid not in set_aside]
            if not cands:
                return None
            t0 = time.perf_counter()
            turn = Turn(
                robot=arm, robots=self.arms, t=t, cubes=cands, known=known, set_aside=set_aside,
                seed=(self.seed + len(self.replan_ms)) % SEED_MODULUS,
            )  # fmt: skip
            decision = self.policy.decide(turn)
            if decision.planned:
                self.replan_ms.append((time.perf_counter() - t0) * 1e3)
                self.replan_cubes.append(decision.view.n_cubes)
            else:
                self.plans_kept += 1
            self.fallbacks += decision.fallback
            if decision.pick is None:
                return None
            arm.policy_start = decision.pick.t_start
            if not self.zones:
                return decision.view, decision.pick
            # The interlock: a pick may not hold a shared zone another robot's committed pick holds.
            pick = self.clear_of_holds(decision.view, arm, decision.pick)
            if pick is not None:
                return decision.view, pick
            self.zone_waits += 1
            set_aside.add(decision.view.cubes[decision.pick.cube].id)
            self.zone_set_aside.add(decision.view.cubes[decision.pick.cube].id)

    def wait(self, arm: _Arm, t: float, t_next_seen: float | None, stop: float | None = None) -> None:
        """Nothing `arm` can do now: it waits for the next event (a cube seen, another robot free, a stop of
        its own); with none to come it is done, and what nobody can meet any more is lost at a later event."""
        later = [a.t_free for a in self.arms if not a.done and a is not arm and a.t_free > t]
        if t_next_seen is not None:
            later.append(t_next_seen)
        if stop is not None:
            later.append(stop)
        if later:
            arm.t_free = max(t, min(later))
            arm.idle_until(t, arm.t_free)
        else:
            arm.done = True
            arm.idle_until(t, math.inf)

    # ------------------------------------------------------------------------------- claims and holds
    def commit(self, arm: _Arm, view: Problem, pick: Pick, t: float) -> None:
        """`arm` commits `pick` at `t`: its cube is claimed for good (sorted by it), the zones it sweeps are
        held, and the arm is busy until the pick is over, at the cube's bin."""
        cid = view.cubes[pick.cube].id
        i = self.index[cid]
        c = self.fed[i]
        seen = self.sightings[cid]
        assert seen.seen_as is not None and seen.confidence is not None
        t_desc = pick.t_contact - view.n_desc * view.dt
        busy = view.approach_time_at(pick.source, pick.cube, pick.k) + (pick.t_finish - t_desc)
        arm.t_grips.append(pick.t_contact)
        arm.t_releases.append(pick.t_release)
        arm.busy_s.append(busy)
        attempt = len(self.failed_picks.get(cid, ()))  # over every robot, from 0
        if grip_holds(self.scene, arm.id, c, seen, attempt, self.seed, arm.cup_diameter_m):
            right = seen.seen_as == c.material
            self.outcomes[cid] = CubeOutcome(
                id=cid, material=c.material, value=float(self.scene.value_of(c)), t_arrive=self.t_arrive[i],
                t_detect=self.t_detect[i], outcome="sorted" if right else "missorted", robot=arm.id,
                t_grip=pick.t_contact, t_busy_s=busy, t_release=pick.t_release, t_outcome=pick.t_release,
                seen_as=seen.seen_as, confidence=seen.confidence, seen_error_m=seen.error_m, bin=seen.seen_as,
                penalty=0.0 if right else float(self.scene.missort_penalty(c.material)),
                **self.failures(cid, binned=True),
            )  # fmt: skip
            self.ledger.add(seen.seen_as, seen.confidence)
        else:
            # The cup did not seal: the cell learns of it at the bin (its vacuum check before the cup opens),
            # and from then on the cube, still on the belt, is another robot's to take; never this one's again.
            self.failed_picks.setdefault(cid, []).append((arm.id, busy, pick.t_release))
            arm.failed.append(cid)
            arm.problem.forbid([cid])
            bisect.insort(self.returning, (pick.t_release, cid))
        self.hold(arm, view, pick, t)
        self.order.append(cid)
        arm.order.append(cid)
        self.starts.append(pick.t_start)
        arm.starts.append(pick.t_start)
        arm.decided.append(t)
        arm.undelayed.append(arm.policy_start)
        if pick.t_start > arm.policy_start:
            self.zone_waits += 1  # the interlock delayed it: another robot held a zone it sweeps
        self.finishes.append(pick.t_finish)
        arm.finishes.append(pick.t_finish)
        arm.t_free, arm.source = pick.t_finish, int(view.cube_bin[pick.cube]) + 1
        if cid in self.outcomes:
            self.forget([cid])
        else:
            self.known.remove(cid)  # claimed until the line learns the grip failed

    def hold(self, arm: _Arm, view: Problem, pick: Pick, t: float) -> None:
        """The shared zones `pick` sweeps are held by `arm` from its start to its finish."""
        if not self.zones:
            return
        used = zones_of_pick(self.zones, arm.n, pick_sweep(view, pick.source, pick.cube, pick.k))
        if used:
            self.holds.append(Hold(robot=arm.n, zones=used, t0=pick.t_start, t1=pick.t_finish))
            self.holds[:] = [h for h in self.holds if h.t1 > t]  # a hold over before now can clash with nothing

    def clear_of_holds(self, view: Problem, arm: _Arm, pick: Pick) -> Pick | None:
        """`pick`, or the same cube's pick delayed until the zones it uses are free; None if that fails."""
        for _ in range(ZONE_RETRIES):
            used = zones_of_pick(self.zones, arm.n, pick_sweep(view, pick.source, pick.cube, pick.k))
            free = free_from(self.holds, arm.n, used, pick.t_start, pick.t_finish) if used else None
            if free is None:
                return pick
            later = view.decode([pick.cube], not_before=[free]).picks
            if not later:
                return None
            pick = later[0]
        return None

    # ------------------------------------------------------------------------------------- the result
    def result(self, wall0: float) -> LineRun:
        """The run as a LineRun (`wall0`: perf_counter at its start)."""
        arms, fed, scene = self.arms, self.fed, self.scene
        # In order of arrival: fixed cubes upstream of the belt start arrive among the fed ones.
        arrival = sorted(range(len(fed)), key=lambda i: (self.t_arrive[i], i))
        cubes = tuple(self.outcomes[fed[i].id] for i in arrival)
        sim_s = max(
            [*(a.finishes[-1] if a.finishes else 0.0 for a in arms), *(c.t_outcome for c in cubes)], default=0.0
        )
        run_scene = scene.with_cubes(
            [cube_dict(fed[i]) for i in self.passed_order], name=f"{scene.name}-run-s{self.seed}"
        )
        return LineRun(
            scene=run_scene,
            planner=self.planner,
            policy=self.policy.name,
            seed=self.seed,
            duration_s=self.duration_s,
            count=self.count,
            cubes=cubes,
            robots=tuple(
                RobotRun(
                    id=a.id,
                    model=a.model,
                    motion=a.problem.motion,
                    order=tuple(a.order),
                    starts=tuple(a.starts),
                    finishes=tuple(a.finishes),
                    grid_dt=a.problem.dt,
                    decided=tuple(a.decided),
                    undelayed=tuple(a.undelayed),
                    stopped=tuple(a.stopped),
                    failed=tuple(a.failed),
                    t_grips=tuple(a.t_grips),
                    t_releases=tuple(a.t_releases),
                    busy_s=tuple(a.busy_s),
                )  # fmt: skip
                for a in arms
            ),
            order=tuple(self.order),
            starts=tuple(self.starts),
            finishes=tuple(self.finishes),
            replan_ms=tuple(self.replan_ms),
            replan_cubes=tuple(self.replan_cubes),
            plans_kept=self.plans_kept,
            fallbacks=self.fallbacks,
            sim_s=float(sim_s),
            wall_s=time.perf_counter() - wall0,
            settings=self.settings,
            drop_size=self.drop_size,
            peak_rows=self.peak_rows,
            paths_cached=sum(a.problem.held()[1] for a in arms),
            zones=self.zones,
            zone_waits=self.zone_waits,
            source_scene=scene,
            faults=self.faults,
            warmup_s=self.warmup_s,
            sightings=self.sightings,
        )


def _fed_cubes(
    scene: Scene, grid_dt: float, seed: int, duration_s: float | None, count: int | None
) -> tuple[Cube, ...]:
    """The scene's fixed cubes (most downstream first) and the feed's stream, on the planning grid."""
    fixed = sorted(scene.cubes, key=lambda c: -float(scene.conveyor.along(c.xyz)))
    fed = tuple(fixed)
    if scene.feed is not None:
        fed += stream(scene, seed=seed, duration_s=duration_s, count=count, grid_dt=grid_dt)
    ids = [c.id for c in fed]
    if len(set(ids)) != len(ids):
        raise SceneError(f"{scene.source}: cubes: a fixed cube's id repeats one of the feed's (f1, f2, ...)")
    return fed


def probe_cubes(scene: Scene) -> list[Cube]:
    """Cubes of the largest size at the belt start, across the belt's width and the feed's lateral range."""
    conv = scene.conveyor
    size = scene.max_cube_size
    edge = conv.width / 2 - size / 2
    laterals = {-edge, 0.0, edge}
    if scene.feed is not None:
        lo, hi = scene.feed.lateral_m
        laterals |= {lo, (lo + hi) / 2, hi}
    material = next(iter(scene.feed.mix)) if scene.feed is not None else scene.cubes[0].material
    probes = []
    for n, lateral in enumerate(sorted({round(x * 1000) / 1000 for x in laterals})):
        xyz = conv.start_xyz + lateral * conv.lateral
        xyz[2] = conv.top_z + size / 2
        probes.append(Cube(id=f"probe{n}", material=material, xyz=xyz, size=size))
    return probes


def _check_reach(
    scene: Scene, settings: ProblemSettings, drop_size: float, probed: list[Problem] | None = None
) -> list[tuple[float, float] | None]:
    """Each robot's reach along the belt (m, for the shared zones), refusing a robot of a several-robot
    line that reaches no part of the belt, and a camera downstream of everything every robot can reach.

    Probes: cubes of the largest size across the belt, on a problem of their own per robot (so the run's
    tables are built exactly as the hindsight's are). A single robot that reaches none of the feed is no
    error: its cubes are simply lost. `probed`, if given, receives each robot's probe problem.
    """
    probes = probe_cubes(scene)
    stretches: list[tuple[float, float] | None] = []
    reached: list[tuple[Problem, np.ndarray]] = []
    last_along: float | None = None
    for n, r in enumerate(scene.robots):
        pr = Problem(scene.for_robot(r.id), settings=settings, cubes=probes, drop_size=drop_size)
        if probed is not None:
            probed.append(pr)
        poses = reach_poses(pr) if len(scene.robots) > 1 else np.zeros((0, 4))
        stretch = reach_stretch(pr, poses) if len(scene.robots) > 1 else None
        if stretch is None and len(scene.robots) > 1:
            raise SceneError(
                f"{scene.source}: robots[{n}] ({r.id}): the {pr.robot.name} at "
                f"{np.round(r.base_xyz, 3).tolist()} reaches no part of the belt"
            )
        stretches.append(stretch)
        reached.append((pr, poses))
        reach = [pr.pickable_interval(i)[1] for i in range(pr.n_cubes) if pr.last_depart[i] >= 0]
        if reach:
            along = max(reach) * scene.conveyor.speed  # m along the belt of the last contact a probe allows
            last_along = along if last_along is None else max(last_along, along)
    if len(scene.robots) > 1:
        _check_bodies(scene, reached)
    camera = scene.camera if scene.feed is not None else None
    if camera is not None and last_along is not None and camera.at_m > last_along:
        who = f"the {pr.robot.name}" if len(scene.robots) == 1 else "any robot"
        raise SceneError(
            f"{scene.source}: camera.at_m: {camera.at_m:g} m is downstream of everything {who} "
            f"can reach (the last pick meets a cube {last_along:.3f} m along the belt)"
        )
    return stretches


def feed_reaches_last_robot_s(scene: Scene, probed: Sequence[Problem]) -> float | None:
    """s: when the feed has reached the last robot, the start of the steady window (app.line.report): a cube
    at the belt start at t = 0 has reached where the most downstream robot's reach begins (the earliest
    contact its probe cubes on the feed's paths allow) and the camera has seen it. None for a batch, or when
    no robot reaches the feed. `probed`: each robot's problem over `probe_cubes` (as _check_reach builds)."""
    if scene.feed is None:
        return None
    lo, hi = scene.feed.lateral_m
    conv = scene.conveyor
    begins = []
    for pr in probed:
        on_feed = [i for i, c in enumerate(pr.cubes) if lo - 5e-4 <= float(conv.across(c.xyz)) <= hi + 5e-4]
        firsts = [pr.pickable_interval(i)[0] for i in on_feed if pr.last_depart[i] >= 0]
        if firsts:  # every probe is at the belt start at t = 0
            begins.append(min(firsts))
    if not begins:
        return None
    return max(max(begins), scene.camera_at_m / conv.speed)


def check_layout(scene: Scene, settings: ProblemSettings | None = None) -> list[Problem]:
    """Refuse, as run_line would before its first cube, a layout the line cannot run (SceneError): a robot
    of several that reaches no belt, bodies that overlap at rest, an arm through another's bin, a camera
    downstream of every reach. For a caller that shows a layout before running it; returns each robot's
    problem over the engine's probe cubes (`probe_cubes`), in scene order, for drawing its reach."""
    probed: list[Problem] = []
    _check_reach(scene, settings or ProblemSettings(), scene.max_cube_size, probed)
    return probed


def _check_bodies(scene: Scene, reached: list[tuple[Problem, np.ndarray]]) -> None:
    """Refuse two robots whose bodies overlap at rest (home), an arm that passes through another robot's
    frame (the links no joint moves) and a bin one robot's arm passes through, on its way (the poses of its
    probe picks: both MoveJs of picks across the belt, from every source)."""
    from app.world.collision import Body, bodies_overlap_at, distance_to_box, distance_to_frame

    bodies = [
        Body(
            pr.robot.urdf_path,
            base_xyz=[float(x) for x in r.base_xyz],
            base_yaw=r.base_yaw,
            joint_names=pr.robot.joint_names,
            name=r.id,
        )
        for r, (pr, _) in zip(scene.robots, reached, strict=True)
    ]
    for a in range(len(bodies)):
        for b in range(a + 1, len(bodies)):
            if bodies_overlap_at(bodies[a], reached[a][0].robot.home_q, bodies[b], reached[b][0].robot.home_q):
                raise SceneError(
                    f"{scene.source}: robots[{b}] ({scene.robots[b].id}): its body overlaps robot "
                    f"{scene.robots[a].id}'s at rest (both at home)"
                )
    frames = [_frame_spheres(body) for body in bodies]
    near_arm = []  # per robot, the box within NEAR_M of every link origin its probe picks take
    for pr, poses in reached:
        points = pr.kin.arm_points(poses).reshape(-1, 3)
        near_arm.append((points.min(axis=0) - NEAR_M, points.max(axis=0) + NEAR_M))
    for a, (body, (_, poses)) in enumerate(zip(bodies, reached, strict=True)):
        lo, hi = near_arm[a]
        for b, frame_of in enumerate(bodies):
            centres, radii = frames[b]
            near = (centres + radii[:, None] >= lo).all(axis=1) & (centres - radii[:, None] <= hi).all(axis=1)
            if b == a or not near.any():
                continue  # the other's frame stands far from everywhere this arm goes: coal need not look
            d, (part_a, part_b) = distance_to_frame(body, poses, frame_of)
            if len(d) and float(d.min()) < 0:
                raise SceneError(
                    f"{scene.source}: robots[{b}] ({scene.robots[b].id}): robot {scene.robots[a].id}'s arm "
                    f"({part_a}) passes through robot {scene.robots[b].id}'s frame ({part_b}) on its way to "
                    f"the belt ({-float(d.min()) * 1e3:.0f} mm deep)"
                )
    for a, (body, (_, poses)) in enumerate(zip(bodies, reached, strict=True)):
        lo, hi = near_arm[a]
        for b, other in enumerate(scene.robots):
            if b == a:
                continue
            for n, bn in enumerate(other.bins):
                half = bn.size_xyz / 2
                if np.any(bn.center_xyz + half < lo) or np.any(bn.center_xyz - half > hi):
                    continue  # far from everywhere the arm goes: coal need not look
                d = distance_to_box(body, poses, bn.center_xyz.tolist(), bn.size_xyz.tolist())
                if float(d.min()) < 0:
                    raise SceneError(
                        f"{scene.source}: robots[{b}].bins[{n}]: robot {scene.robots[a].id}'s arm passes "
                        f"through robot {other.id}'s {bn.material} bin on its way to the belt"
                    )


def _frame_spheres(body: Any) -> tuple[np.ndarray, np.ndarray]:
    """World centres (S, 3) and radii (S,) m of the bounding spheres of a body's frame (the shapes of the links
    no joint moves: where they stand does not depend on the joints)."""
    standing = body.fixed_links()
    shapes = [s for s in body.link_shapes if s.link in standing]
    links = body.link_poses(np.zeros(len(body.joint_names)))
    centres = [
        (links[s.link][0] @ s.T_link_shape @ np.append(s.center_shape, 1.0))[:3] for s in shapes
    ]  # fmt: skip
    return np.array(centres).reshape(-1, 3), np.array([s.radius for s in shapes], dtype=float)


def line_simulation(run: LineRun, robot_id: str, *, dt: float = LINE_TRAJECTORY_DT) -> Simulation:
    """One robot's whole run, simulated by the batch path over every fed cube (its sampled trajectory).

    Every committed pick was the earliest-finish pick of its cube from the arm's state when it was
    decided (or from when a held zone freed), on the same grid; so decoding the robot's committed order
    on the clairvoyant tables, each pick starting no earlier than it did, reproduces the run exactly.
    That is checked here.
    """
    mine = run.robot_run(robot_id)
    problem = run.seen_problem(robot_id)
    order = [problem.cube_index(cid) for cid in mine.order]
    sim = simulate(problem, order, dt, not_before=mine.starts)
    picks = sim.decoded.picks
    replay = [(problem.cubes[p.cube].id, p.t_finish) for p in picks]
    if [r[0] for r in replay] != list(mine.order) or not np.allclose(
        [r[1] for r in replay], mine.finishes, rtol=0.0, atol=1e-9
    ):
        raise RuntimeError(f"robot {robot_id}'s committed picks do not replay on the clairvoyant tables")
    return sim


def line_program(
    run: LineRun, robot_id: str | None = None, *, dt: float = LINE_TRAJECTORY_DT, sim: Simulation | None = None
) -> Program:
    """One robot's whole run as a sortcell.program/1 (its `line_simulation`, or `sim` if already made).

    The cubes other robots gripped are listed in `summary.taken_elsewhere`.
    """
    if robot_id is None:
        if len(run.robots) > 1:
            raise SceneError(f"the run has {len(run.robots)} robots: name the robot whose program to compile")
        robot_id = run.robots[0].id
    if sim is None:
        sim = line_simulation(run, robot_id, dt=dt)
    params: dict[str, object] = {"line": True, "replans": len(run.replan_ms), "fallbacks": run.fallbacks}
    if len(run.robots) > 1:
        params |= {"policy": run.policy, "robot": robot_id}
    record = {
        "name": run.planner,
        "seed": run.seed,
        "params": params,
        "plan_time_s": float(sum(run.replan_ms) / 1e3),
    }
    elsewhere = [
        {"cube": c.id, "robot": c.robot, "t_grip": float(c.t_grip)}
        for c in run.cubes
        if c.outcome in ("sorted", "missorted") and c.robot != robot_id and c.t_grip is not None
    ]
    failed = run.robot_run(robot_id).failed
    return compile_program(
        sim, planner=record, taken_elsewhere=elsewhere or None, truth=run.scene.for_robot(robot_id),
        failed_grips=failed,
    )  # fmt: skip


def line_programs(
    run: LineRun, *, dt: float = LINE_TRAJECTORY_DT, sims: Mapping[str, Simulation] | None = None
) -> dict[str, Program]:
    """Every robot's program, by robot id (scene order); `sims` are their line_simulation if already made."""
    sims = sims or {}
    return {r.id: line_program(run, r.id, dt=dt, sim=sims.get(r.id)) for r in run.robots}


def cell_manifest(run: LineRun, programs: dict[str, Program], files: dict[str, str]) -> dict[str, object]:
    """The run's sortcell.cell/1 manifest: its scene, each robot's id, model and program file, the totals.

    `files`: robot id -> program file name, relative to the manifest's folder.
    """
    from app.world.collision import CLEARANCE_M  # here: collision loads coal, which a run of one robot never needs

    robots: list[dict[str, Any]] = []
    for r in run.robots:
        summary = programs[r.id].summary
        entry = {
            "id": r.id,
            "model": r.model,
            "program": files[r.id],
            "picked": len(summary["picked"]),
            "value": float(summary["total_value"]),
        }
        if "net_value" in summary:  # what it binned wrong, and its value less their penalties
            entry |= {"missorted": len(summary.get("missorted", [])), "net_value": float(summary["net_value"])}
        robots.append(entry)
    return {
        "format": CELL_FORMAT,
        "scene": run.scene.data,
        "policy": run.policy,
        "planner": run.planner,
        "seed": run.seed,
        "clearance_m": CLEARANCE_M,
        "robots": robots,
        "totals": {
            "picked": sum(int(x["picked"]) for x in robots),
            "value": float(sum(x["value"] for x in robots)),
        }
        | (
            {
                "missorted": sum(int(x["missorted"]) for x in robots),
                "net_value": float(sum(x["net_value"] for x in robots)),
            }
            if all("net_value" in x for x in robots)
            else {}
        ),
    }


__all__ = [
    "CELL_FORMAT",
    "LINE_TRAJECTORY_DT",
    "LOSS_REASONS",
    "CubeOutcome",
    "LineRun",
    "RobotRun",
    "cell_manifest",
    "check_layout",
    "feed_reaches_last_robot_s",
    "line_program",
    "line_programs",
    "line_simulation",
    "probe_cubes",
    "run_line",
]
