"""The robot catalogue: what each robot of robots/ is and how fast it sorts, by our own timing model.

A line designer compares robots by their standard cycle (the vendors' figure: 25 mm up, 300 mm across,
25 mm down, and back) and by picks per minute on a dense belt. Both are computed here from the robot's
URDF and robot.json with the same IK and MoveJ timing the planner uses, so they are the numbers the
planner will live with, not datasheet copies. Figures are per motion profile of `app.world.motion.MOTIONS`
(a dict keyed by profile name: "trapezoid", "jerk"), each timed by that profile's own MoveJs and tables.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from app.errors import RobotError
from app.world.kinematics import Kinematics
from app.world.motion import MOTIONS, MotionProfile, motion_profile
from app.world.robot import Robot, available_robots, load_robot

CYCLE_UP = 0.025  # m: the standard cycle's vertical moves
CYCLE_ACROSS = 0.300  # m: its horizontal move
CYCLE_GRID = 0.05  # m: spacing of the chord placements searched
CYCLE_HEIGHTS = (0.25, 0.5)  # shares of the tool's height range at which the low chord is tried
DENSE_SEED = 0
DENSE_CUBES = 40
DENSE_SPACING = 0.02  # m of belt per cube: several cubes always within reach, for every robot here
REACH_SAMPLES = 2000


@dataclass(frozen=True, kw_only=True)
class StandardCycle:
    """The standard cycle at its fastest placement: waypoints (7, 3) m in the base frame, joints (7, 4)."""

    p_base: np.ndarray
    q: np.ndarray
    move_s: dict[str, list[float]]  # per profile: the six MoveJ durations
    total_s: dict[str, float]


@dataclass(frozen=True, kw_only=True)
class RobotFigures:
    """One catalogue row."""

    name: str
    robot_class: str
    kinematic_type: str
    reach_m: float
    joints: list[dict]
    standard_cycle: StandardCycle
    pick_s: dict[str, float]
    picks_per_min: dict[str, float]
    dense_picks: dict[str, int]  # per profile: the picks the mean is over
    precompute_s: dict[str, float]  # s per profile: building the dense scene's tables (the benchmark's)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "class": self.robot_class,
            "kinematic_type": self.kinematic_type,
            "reach_m": round(self.reach_m, 4),
            "joints": self.joints,
            "standard_cycle_s": {k: round(v, 4) for k, v in self.standard_cycle.total_s.items()},
            "pick_s": {k: round(v, 4) for k, v in self.pick_s.items()},
            "picks_per_min": {k: round(v, 1) for k, v in self.picks_per_min.items()},
            "dense_belt": {
                "seed": DENSE_SEED,
                "cubes": DENSE_CUBES,
                "spacing_m": DENSE_SPACING,
                "picks": dict(self.dense_picks),
            },
        }


def _tool_down_samples(robot: Robot, kin: Kinematics, n: int) -> np.ndarray:
    """(n, 3) m base-frame tool positions of random joint vectors with the tool pointing down."""
    rng = np.random.default_rng(0)
    out: list[np.ndarray] = []
    while len(out) < n:
        q = rng.uniform(robot.q_lower, robot.q_upper)
        if robot.kinematic_type == "articulated":
            q[3] = -(q[1] + q[2])  # parallel pitch axes: the tool points down exactly then
            if not robot.within_limits(q):
                continue
        out.append(kin.fk(q)[:3, 3])
    return np.array(out)


def reach(robot: Robot, kin: Kinematics | None = None) -> float:
    """Largest horizontal distance (m) of the tool from the base frame's z axis with the tool pointing down.

    Sampled over the joint limits (FK). For a Cartesian robot, whose base frame is its frame's corner,
    this is about the diagonal of its x-y stroke.
    """
    kin = kin or Kinematics(robot, np.zeros(3), 0.0)
    p = _tool_down_samples(robot, kin, REACH_SAMPLES)
    return float(np.max(np.hypot(p[:, 0], p[:, 1])))


def standard_cycle_waypoints(center: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(7, 3) m: low start, up 25 mm, across 300 mm, down 25 mm, then the same back to the start."""
    up = np.array([0.0, 0.0, CYCLE_UP])
    a = center - direction * CYCLE_ACROSS / 2
    b = center + direction * CYCLE_ACROSS / 2
    return np.array([a, a + up, b + up, b, b + up, a + up, a])


def standard_cycle(robot: Robot, kin: Kinematics | None = None) -> StandardCycle:
    """The standard cycle by our model: synchronised MoveJs between IK poses, at its fastest placement.

    Vendors publish the cycle at the best spot of the workspace; we search chord placements (centre on a
    5 cm grid over the reachable area, along base x or y, at two heights) and keep the fastest that IK
    reaches at every waypoint, each pose warm-started from the last (one elbow branch for the cycle).
    The placement is chosen by the trapezoid's time; every profile times the same joint path.
    """
    kin = kin or Kinematics(robot, np.zeros(3), 0.0)
    profiles = _profiles(robot)
    samples = _tool_down_samples(robot, kin, REACH_SAMPLES // 4)
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    xs = np.arange(lo[0], hi[0] + 1e-9, CYCLE_GRID)
    ys = np.arange(lo[1], hi[1] + 1e-9, CYCLE_GRID)
    zs = [lo[2] + s * (hi[2] - lo[2] - CYCLE_UP) for s in CYCLE_HEIGHTS]
    for z in zs:
        for x in xs:
            for y in ys:
                for direction in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
                    p = standard_cycle_waypoints(np.array([x, y, z]), direction)
                    q = _ik_chain(kin, p)
                    if q is None:
                        continue
                    trapezoid = float(np.sum(profiles["trapezoid"].duration(q[:-1], q[1:])))
                    if best is None or trapezoid < best[0] - 1e-12:
                        best = (trapezoid, p, q)
    if best is None:
        raise RobotError(f"{robot.directory}: no placement of the standard cycle (25/300/25 mm) is within reach")
    _, p, q = best
    moves = {m: [float(x) for x in prof.duration(q[:-1], q[1:])] for m, prof in profiles.items()}
    return StandardCycle(p_base=p, q=q, move_s=moves, total_s={m: float(sum(v)) for m, v in moves.items()})


def _profiles(robot: Robot) -> dict[str, MotionProfile]:
    """Every motion profile of the robot, by name (jerk needs the robot's jerk limits: a RobotError else)."""
    return {m: motion_profile(robot, m) for m in MOTIONS}


def _ik_chain(kin: Kinematics, p_base: np.ndarray) -> np.ndarray | None:
    """IK (7, 4) of base-frame waypoints, each warm-started from the last; None if one is out of reach."""
    q = np.zeros((len(p_base), 4))
    prev = None
    for j, p in enumerate(p_base):
        p_world = kin.T_world_base[:3, :3] @ p + kin.T_world_base[:3, 3]
        qj = kin.ik(p_world, prev)
        if qj is None:
            return None
        q[j] = prev = qj
    return q


def dense_belt(robot: Robot, *, seed: int = DENSE_SEED) -> tuple[dict[str, list[float]], dict[str, float]]:
    """Pick durations (s) per profile made by the default planner on a dense random scene of the
    robot's own cell (a cube always within reach), and the scene's precompute time (s), per profile.

    A pick lasts from the moment the robot is free (the previous release dwell over) to the end of its
    own release dwell, waits included. The first pick is left out: it starts at home at t = 0 and waits
    for the belt to bring the first cube into reach, which a running line never does.
    """
    from app.planning import DEFAULT_PLANNER, run_planner
    from app.planning.problem import Problem, ProblemSettings
    from app.world.random_scene import random_scene_dict
    from app.world.scene_file import scene_from_dict

    data = random_scene_dict(seed=seed, n_cubes=DENSE_CUBES, robot=robot.model, spacing=DENSE_SPACING)
    scene = scene_from_dict(data, source=data["name"])
    durations: dict[str, list[float]] = {}
    precompute: dict[str, float] = {}
    for profile in MOTIONS:  # one problem per profile: its tables are timed by the profile
        t0 = time.perf_counter()
        problem = Problem(scene, settings=ProblemSettings(motion=profile), robot=robot)
        precompute[profile] = time.perf_counter() - t0
        result = run_planner(problem, DEFAULT_PLANNER, seed=seed)
        decoded = problem.decode(list(result.order))
        durations[profile] = [p.t_finish - p.t_start for p in decoded.picks[1:]]
    return durations, precompute


def robot_figures(name: str) -> RobotFigures:
    """Everything the catalogue says about one robot (a folder name of robots/ or a user's folder)."""
    robot = load_robot(name)
    kin = Kinematics(robot, np.zeros(3), 0.0)
    cycle = standard_cycle(robot, kin)
    durations, precompute = dense_belt(robot)
    pick_s = {m: float(np.mean(d)) for m, d in durations.items()}
    return RobotFigures(
        name=robot.name,
        robot_class=robot_class(robot),
        kinematic_type=robot.kinematic_type,
        reach_m=reach(robot, kin),
        joints=[
            {
                "name": n,
                "type": t,
                "unit": "m" if t == "prismatic" else "rad",
                "position": [float(lo), float(hi)],
                "velocity": float(v),
                "acceleration": float(a),
            }
            for n, t, lo, hi, v, a in zip(
                robot.joint_names,
                robot.joint_types,
                robot.q_lower,
                robot.q_upper,
                robot.velocity_limits,
                robot.acceleration_limits,
                strict=True,
            )
        ],
        standard_cycle=cycle,
        pick_s=pick_s,
        picks_per_min={m: 60.0 / s for m, s in pick_s.items()},
        dense_picks={m: len(d) for m, d in durations.items()},
        precompute_s=precompute,
    )


def robot_class(robot: Robot) -> str:
    """The class a robot stands for: the description in its robot.json."""
    import json

    try:
        spec = json.loads((robot.directory / "robot.json").read_text())
    except (OSError, ValueError):
        return ""
    description = spec.get("description", "") if isinstance(spec, dict) else ""
    return description if isinstance(description, str) else ""


def catalog(names: list[str] | None = None) -> list[RobotFigures]:
    """Figures of every robot of robots/ (or of the named ones), in name order."""
    return [robot_figures(n) for n in (names if names is not None else available_robots())]


def robots_table(rows: list[RobotFigures]) -> str:
    """The catalogue as a text table: one block per robot, its joints below it."""
    lines: list[str] = []
    for r in rows:
        cycle = ", ".join(f"{m} {v:.3f} s" for m, v in r.standard_cycle.total_s.items())
        pick = ", ".join(
            f"{m} {r.pick_s[m]:.3f} s = {r.picks_per_min[m]:.1f}/min ({r.dense_picks[m]} picks)" for m in r.pick_s
        )
        lines += [
            f"{r.name} ({r.kinematic_type}): {r.robot_class}",
            f"  reach {r.reach_m:.3f} m; standard cycle (25/300/25 mm): {cycle}",
            f"  dense belt: {pick}",
            "  joint             type       limits                 max speed     max accel",
        ]
        for j in r.joints:
            u = j["unit"]
            lo, hi = j["position"]
            lines.append(
                f"  {j['name']:<17} {j['type']:<10} {lo:>+8.3f} .. {hi:>+7.3f} {u:<4}"
                f" {j['velocity']:>7.2f} {u}/s {j['acceleration']:>7.1f} {u}/s^2"
            )
        lines.append("")
    return "\n".join(lines).rstrip()
