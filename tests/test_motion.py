"""Jerk-limited motion: ruckig MoveJs within their limits, smooth joins, verified programs and clear errors."""

import copy
import functools
import json
import math
import shutil

import numpy as np
import pytest
import ruckig
from hypothesis import given, settings
from hypothesis import strategies as st

from app.cli.main import main
from app.errors import RobotError, SortCellError
from app.paths import DEFAULT_SCENE, ROBOTS_DIR
from app.planning import DEFAULT_PLANNER, run_planner
from app.planning.problem import Problem, ProblemSettings
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.verify import verify_file, verify_program
from app.world.motion import JerkProfile, MotionError, motion_profile
from app.world.random_scene import cell_for, random_scene_dict
from app.world.robot import load_robot
from app.world.scene_file import load_scene, scene_from_dict
from tests.golden.regenerate import PLANNER, arrival_order
from tests.support.problems import ROBOTS
from tests.support.tiers import slow_except

# arm4's limits restated from robots/arm4 (robot.urdf velocities, robot.json accelerations and jerks)
ARM4_V = np.array([2.0, 2.0, 2.0, 3.0])  # rad/s
ARM4_A = np.array([8.0, 10.0, 10.0, 15.0])  # rad/s^2
ARM4_J = np.array([160.0, 200.0, 200.0, 300.0])  # rad/s^3
q4 = st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=4, max_size=4).map(np.array)


@functools.cache
def _arm4():
    robot = load_robot("arm4")
    assert np.array_equal(robot.velocity_limits, ARM4_V)
    assert np.array_equal(robot.acceleration_limits, ARM4_A)
    assert np.array_equal(robot.jerk_limits, ARM4_J)
    return robot


@functools.cache
def _problem(robot: str, motion: str, seed: int | None = None) -> Problem:
    """The robot's own cell (seed None: scenes/paper.json for arm4) or a random nine-cube scene of it."""
    if seed is None:
        scene = load_scene(cell_for(robot))
    else:
        data = random_scene_dict(seed=seed, n_cubes=9, robot=robot)
        scene = scene_from_dict(data, source=data["name"])
    return Problem(scene, settings=ProblemSettings(motion=motion))


@functools.cache
def _jerk_program(robot: str = "arm4") -> dict:
    problem = _problem(robot, "jerk")
    data = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert verify_program(data) == []
    return data


def _trapezoid_time(q0: np.ndarray, q1: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Synchronised trapezoid, restated: each joint's minimum time, the slowest sets the move's."""
    d = np.abs(q1 - q0)
    return float(np.max(np.where(d < v * v / a, 2 * np.sqrt(d / a), d / v + v / a)))


# ------------------------------------------------------------------------------------- the profile
@settings(max_examples=40, deadline=None)
@given(q0=q4, q1=q4)
def test_a_ruckig_movej_arrives_at_rest_within_velocity_acceleration_and_jerk_limits(q0, q1):
    if np.max(np.abs(q1 - q0)) < 0.05:
        q1 = q0 + np.array([0.3, -0.2, 0.1, 0.5])
    profile = JerkProfile(_arm4())
    T = float(profile.duration(q0, q1))
    dt = 1e-3
    tau = np.arange(0.0, T + 3 * dt, dt)  # three samples past the end: it must stay put
    q = profile.sample(q0, q1, T, tau)
    assert np.allclose(q[0], q0, atol=1e-12) and np.allclose(q[-1], q1, atol=1e-9)
    assert np.allclose(profile.sample(q0, q1, T, np.array([T]))[0], q1, atol=1e-9)
    vel = np.abs(np.diff(q, axis=0)) / dt
    acc = np.abs(np.diff(q, 2, axis=0)) / dt**2
    jerk = np.abs(np.diff(q, 3, axis=0)) / dt**3
    assert np.all(vel <= ARM4_V * (1 + 1e-6) + 1e-6)
    assert np.all(acc <= ARM4_A * (1 + 1e-6) + 1e-6)
    assert np.all(jerk <= ARM4_J * (1 + 1e-6) + 1e-6)
    # time-optimal: some joint uses its full jerk (the profile is not just slow)
    assert np.max(jerk / ARM4_J) > 0.95
    # synchronised: every moving joint is still moving just before the end
    moving = np.abs(q1 - q0) > 1e-3
    assert np.all(np.abs(q[int(0.9 * T / dt)] - q1)[moving] > 0)


@settings(max_examples=100, deadline=None)
@given(q0=q4, q1=q4)
def test_a_jerk_movej_is_never_shorter_than_the_trapezoid_of_the_same_limits(q0, q1):
    jerk_time = float(JerkProfile(_arm4()).duration(q0, q1))
    # 1e-7 s: ruckig calls a move below its position precision (~1e-16 rad) instant, where the trapezoid
    # takes 2 sqrt(d / a), about 1e-8 s for d = 2.2e-16 rad
    assert jerk_time >= _trapezoid_time(q0, q1, ARM4_V, ARM4_A) - 1e-7


def test_a_movej_stretched_past_its_optimum_still_arrives_on_time_within_limits():
    q0, q1 = np.zeros(4), np.array([1.0, -0.5, 0.3, 0.0])
    profile = JerkProfile(_arm4())
    T = float(profile.duration(q0, q1)) + 0.4
    dt = 1e-3
    q = profile.sample(q0, q1, T, np.arange(0.0, T + dt / 2, dt))
    assert np.allclose(q[-1], q1, atol=1e-9)
    assert np.all(np.abs(np.diff(q, 3, axis=0)) / dt**3 <= ARM4_J * (1 + 1e-6) + 1e-6)
    assert not np.allclose(q[int((T - 0.2) / dt)], q1, atol=1e-4)  # it uses the time it was given


def test_the_tables_time_every_valid_pick_with_ruckig_and_no_faster_than_the_trapezoid():
    jerk, trap = _problem("arm4", "jerk"), _problem("arm4", "trapezoid")
    otg, inp, traj = ruckig.Ruckig(4), ruckig.InputParameter(4), ruckig.Trajectory(4)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = ARM4_V.tolist(), ARM4_A.tolist(), ARM4_J.tolist()
    cells = np.argwhere(jerk.valid & trap.valid)
    rng = np.random.default_rng(0)
    for i, k in cells[rng.choice(len(cells), 25, replace=False)]:
        for s, q_source in enumerate(jerk.q_sources):
            inp.current_position = q_source.tolist()
            inp.target_position = jerk.q_above[i, k - jerk.n_desc].tolist()
            assert otg.calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
            assert jerk.approach_time[s, i, k] == pytest.approx(traj.duration, abs=1e-9)
            assert jerk.approach_time[s, i, k] >= trap.approach_time[s, i, k] - 1e-9
    assert np.all(np.isinf(jerk.carry_time[~jerk.valid]))  # invalid cells cost no ruckig call


# ---------------------------------------------------------------------------- smooth joins, verify
def _acceleration_jumps(sim) -> list[float]:
    """|a(after) - a(before)| (rad/s^2, worst joint) around every join of two motions, by second differences.

    a(before) is centred two samples before the join, a(after) three after: 5 dt apart.
    """
    q, dt, jumps = sim.q, sim.dt, []
    for m in sim.motions[1:]:
        n = int(math.floor(m.t0 / dt + 1e-9))
        if n < 3 or n + 4 >= len(q):
            continue
        a_before = (q[n - 3] - 2 * q[n - 2] + q[n - 1]) / dt**2
        a_after = (q[n + 2] - 2 * q[n + 3] + q[n + 4]) / dt**2
        jumps.append(float(np.max(np.abs(a_after - a_before) / 1.0)))
    return jumps


def test_the_acceleration_is_continuous_at_every_join_in_jerk_mode_and_jumps_in_trapezoid_mode():
    dt = 0.002
    bound = float(np.max(ARM4_J)) * 5 * dt  # what a jerk within its limit can change in 5 dt: 3 rad/s^2
    smooth = _problem("arm4", "jerk")
    sim = simulate(smooth, arrival_order(smooth.scene), dt=dt)
    kinds = {m.kind for m in sim.motions}
    assert {"MoveJ", "Approach", "Grip", "Lift", "Release"} <= kinds
    jumps = _acceleration_jumps(sim)
    assert len(jumps) == len(sim.motions) - 1
    assert max(jumps) <= bound
    trap = _problem("arm4", "trapezoid")
    jumps_trap = _acceleration_jumps(simulate(trap, arrival_order(trap.scene), dt=dt))
    assert max(jumps_trap) > 4 * bound  # a MoveJ starting at full acceleration (8 rad/s^2 and more)


@pytest.mark.parametrize("motion", ["trapezoid", "jerk"])
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("seed", slow_except([None, 5, 11], [None]))
def test_programs_of_every_robot_and_profile_pass_verify_on_its_own_cell_and_random_scenes_of_it(
    robot, seed, motion
):
    problem = _problem(robot, motion, seed)
    assert problem.scene.robot.model == robot and problem.motion == motion
    spec = json.loads((ROBOTS_DIR / robot / "robot.json").read_text())
    plans = (
        arrival_order(problem.scene),
        list(np.random.default_rng(3).permutation(problem.n_cubes)),
        list(run_planner(problem, DEFAULT_PLANNER, seed=0).order),
    )
    for order in plans:
        data = compile_program(simulate(problem, order), planner=PLANNER).to_dict()
        if motion == "jerk":
            assert data["robot"]["motion"] == "jerk"
            assert data["robot"]["limits"]["jerk"] == spec["jerk_limits"]
        assert data["summary"]["picked"]
        assert verify_program(data) == []


def test_a_trapezoid_program_names_no_motion_and_no_jerk_limits_as_before():
    problem = _problem("arm4", "trapezoid")
    data = compile_program(simulate(problem, arrival_order(problem.scene)), planner=PLANNER).to_dict()
    assert "motion" not in data["robot"] and "jerk" not in data["robot"]["limits"]


def _quiet_movej_sample(data: dict, joint: int) -> int:
    """A sample in the middle of a MoveJ where `joint` barely accelerates, below 0.9 of its speed limit."""
    q, dt = np.asarray(data["trajectory"]["q"]), data["trajectory"]["dt"]
    best = None
    for ins in data["instructions"]:
        if ins["type"] == "MoveJ" and ins["duration"] > 0.4:
            lo, hi = int(ins["t"] / dt) + 5, int((ins["t"] + ins["duration"]) / dt) - 5
            acc = np.abs(q[lo - 1 : hi - 1, joint] - 2 * q[lo:hi, joint] + q[lo + 1 : hi + 1, joint]) / dt**2
            vel = np.abs(q[lo + 1 : hi + 1, joint] - q[lo - 1 : hi - 1, joint]) / (2 * dt)
            acc = np.where(vel < 0.9 * ARM4_V[joint], acc, np.inf)  # room for the spike's speed too
            n = lo + int(np.argmin(acc))
            if best is None or acc.min() < best[0]:
                best = (float(acc.min()), n)
    assert best is not None and best[0] < 1.0
    return best[1]


def test_a_planted_jerk_spike_within_velocity_and_acceleration_limits_fails_verify_by_one_line():
    data = copy.deepcopy(_jerk_program())
    n = _quiet_movej_sample(data, 1)
    data["trajectory"]["q"][n][1] += 1e-4  # third differences 3 * 1e-4 / (0.01 s)^3 = 300 rad/s^3 > 200
    q, dt = np.asarray(data["trajectory"]["q"]), data["trajectory"]["dt"]
    assert np.all(np.abs(np.diff(q, axis=0)) / dt <= ARM4_V * (1 + 1e-6))
    assert np.all(np.abs(np.diff(q, 2, axis=0)) / dt**2 <= ARM4_A * (1 + 1e-6))
    lines = verify_program(data)
    assert len(lines) == 1 and lines[0].startswith("limits: joint shoulder: jerk "), lines
    assert "exceeds its limit 200 rad/s^3" in lines[0]
    trapezoid = copy.deepcopy(data)  # the same trajectory claimed as trapezoid: jerk is not checked
    del trapezoid["robot"]["motion"]
    assert verify_program(trapezoid) == []


@pytest.mark.parametrize("joint", [0, 1, 2, 3])
def test_the_jerk_tolerance_is_one_millionth_of_the_limit_plus_a_millionth(joint):
    data = _jerk_program()
    q, dt = np.asarray(data["trajectory"]["q"]), data["trajectory"]["dt"]
    worst = float(np.max(np.abs(np.diff(q[:, joint], 3))) / dt**3)
    assert worst > 0.5 * ARM4_J[joint]
    edge = (worst - 1e-6) / (1 + 1e-6)  # a limit exactly at the tolerance
    for limit, fails in ((edge - 1e-5, True), (edge + 1e-5, False)):
        tampered = copy.deepcopy(data)
        tampered["robot"]["limits"]["jerk"][joint] = limit
        lines = [x for x in verify_program(tampered) if x.startswith("limits: ")]
        assert bool(lines) == fails, (limit, lines)
        if fails:
            assert len(lines) == 1 and "jerk" in lines[0]


def test_program_jerk_limits_looser_than_the_model_or_missing_fail_verify():
    data = copy.deepcopy(_jerk_program())
    data["robot"]["limits"]["jerk"][0] = 161.0
    assert "robot: limits.jerk of joint base_yaw (161) is above the model's (160)" in verify_program(data)
    del data["robot"]["limits"]["jerk"]
    assert verify_program(data) == ["robot: motion is jerk, but limits.jerk does not give 4 jerk limits"]


def test_lower_jerk_limits_narrow_the_pickable_windows_and_their_programs_still_verify(tmp_path, monkeypatch):
    """The tracking-rate estimate bounds the quintic ramps' joint jerk: what it lets through verifies."""
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "arm4")
    low = [88.0, 110.0, 110.0, 165.0]  # 0.55 of arm4's: the vertical approach's 60 h / T^3 now binds
    _edit_robot(tmp_path, jerk_limits=low)
    scene = load_scene(DEFAULT_SCENE)
    problem = Problem(scene, robot=load_robot("arm4", tmp_path), settings=ProblemSettings(motion="jerk"))
    full = _problem("arm4", "jerk")
    assert problem.valid.sum() < full.valid.sum() and not np.any(problem.valid & ~full.valid)
    data = compile_program(simulate(problem, arrival_order(scene)), planner=PLANNER).to_dict()
    assert data["robot"]["limits"]["jerk"] == low and len(data["summary"]["picked"]) >= 4
    monkeypatch.setattr("app.verify.program.ROBOTS_DIR", tmp_path)
    data["robot"]["urdf"] = str(tmp_path / "arm4" / "robot.urdf")
    assert verify_program(data) == []


# ---------------------------------------------------------------------------------- bad input, CLI
@pytest.fixture
def robots_copy(tmp_path):
    shutil.copytree(ROBOTS_DIR / "arm4", tmp_path / "arm4")
    return tmp_path


def _edit_robot(robots_dir, **changes):
    path = robots_dir / "arm4" / "robot.json"
    spec = json.loads(path.read_text())
    for key, value in changes.items():
        spec.pop(key) if value is None else spec.update({key: value})
    path.write_text(json.dumps(spec))
    return path


@pytest.mark.parametrize("jerk_limits", [None, [160.0, 0.0, 200.0, 300.0], [160.0, 200.0, -1.0, 300.0]])
def test_jerk_motion_without_positive_jerk_limits_is_one_line_naming_the_robot_file_and_field(
    robots_copy, jerk_limits
):
    path = _edit_robot(robots_copy, jerk_limits=jerk_limits)
    robot = load_robot("arm4", robots_copy)  # fine for the trapezoid profile
    scene = load_scene(DEFAULT_SCENE)
    assert Problem(scene, robot=robot).motion == "trapezoid"
    with pytest.raises(RobotError) as err:
        Problem(scene, robot=robot, settings=ProblemSettings(motion="jerk"))
    message = str(err.value)
    assert message.startswith(f"{path}: jerk_limits: robot arm4 needs 4 positive jerk limits")
    assert "\n" not in message
    _edit_robot(robots_copy, motion="jerk")  # the robot's own default asks for jerk too
    with pytest.raises(RobotError, match="jerk_limits"):
        Problem(scene, robot=load_robot("arm4", robots_copy))


def test_a_robots_default_motion_applies_unless_overridden(robots_copy):
    _edit_robot(robots_copy, motion="jerk")
    robot, scene = load_robot("arm4", robots_copy), load_scene(DEFAULT_SCENE)
    assert robot.motion == "jerk" and _arm4().motion == "trapezoid"
    assert Problem(scene, robot=robot).motion == "jerk"
    assert Problem(scene, robot=robot, settings=ProblemSettings(motion="trapezoid")).motion == "trapezoid"


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"motion": "smooth"}, "motion must be one of"),
        ({"jerk_limits": "fast"}, "jerk_limits: must be 4 finite numbers"),
    ],
)
def test_a_bad_motion_field_in_robot_json_is_one_line_naming_the_file(robots_copy, changes, needle):
    path = _edit_robot(robots_copy, **changes)
    with pytest.raises(RobotError) as err:
        load_robot("arm4", robots_copy)
    assert str(err.value).startswith(f"{path}: {needle}") and "\n" not in str(err.value)


def test_an_unknown_motion_name_is_one_error_naming_the_field():
    with pytest.raises(MotionError, match=r"^motion: unknown motion 'smooth' \(known: trapezoid, jerk\)$"):
        ProblemSettings(motion="smooth")
    with pytest.raises(MotionError):
        motion_profile(_arm4(), "smooth")


def test_a_move_on_ruckigs_profile_boundary_is_timed_between_its_neighbouring_jerk_limits():
    # x moves 2 a^3 / j^2 = 2 * 18^3 / 1800^2 = 3.6 mm: exactly where ruckig 0.19 fails numerically.
    robot = load_robot("gantry4")
    assert robot.acceleration_limits[0] == 18.0 and robot.jerk_limits[0] == 1800.0
    q0, q1 = np.array([0.75, 0.09, 0.295, 0.0]), np.array([0.7536, 0.09, 0.295, 0.0])
    t = float(JerkProfile(robot).duration(q0, q1))

    def ruckig_time(jerk_x: float) -> float:
        otg, inp, traj = ruckig.Ruckig(4), ruckig.InputParameter(4), ruckig.Trajectory(4)
        inp.max_velocity, inp.max_acceleration = robot.velocity_limits.tolist(), robot.acceleration_limits.tolist()
        inp.max_jerk = [jerk_x, *robot.jerk_limits[1:].tolist()]
        inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
        otg.calculate(inp, traj)
        return traj.duration

    assert ruckig_time(1810.0) < t < ruckig_time(1790.0)  # more jerk, a shorter move
    assert t == pytest.approx(_rest_to_rest_single_axis(0.0036, 2.5, 18.0, 1800.0), abs=1e-9)


def _rest_to_rest_single_axis(d: float, v: float, a: float, j: float) -> float:
    """Time-optimal rest-to-rest move of one axis when it just reaches `a` and never `v`: restated,
    four jerk phases of a / j each (d = 2 a^3 / j^2 exactly)."""
    assert d == pytest.approx(2 * a**3 / j**2) and a * a / j < v
    return 4 * a / j


def test_ruckig_failing_on_a_move_is_one_error_naming_the_robot():
    with pytest.raises(MotionError) as err:
        JerkProfile(_arm4()).duration(np.array([np.nan, 0.0, 0.0, 0.0]), np.zeros(4))
    assert isinstance(err.value, SortCellError)
    assert str(err.value).startswith("robot arm4: ruckig cannot time the MoveJ") and "\n" not in str(err.value)


@pytest.mark.parametrize("command", ["plan", "simulate", "compare"])
def test_an_unknown_motion_on_the_command_line_is_one_line_and_exit_2(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--motion", "smooth"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--motion: invalid choice: 'smooth'" in err


@pytest.mark.slow
def test_plan_with_motion_jerk_writes_a_jerk_program_that_verifies(tmp_path, capsys):
    out = tmp_path / "jerk.json"
    assert main(["plan", "--robot", "scara4", "--motion", "jerk", "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["robot"]["motion"] == "jerk" and len(data["robot"]["limits"]["jerk"]) == 4
    assert verify_file(out) == (0, [])


def test_simulate_and_compare_pass_the_motion_through(capsys):
    cycles = {}
    for motion in ("trapezoid", "jerk"):
        assert main(["simulate", "--motion", motion]) == 0
        cycles[motion] = float(capsys.readouterr().out.rsplit("cycle time ", 1)[1].split()[0])
        problem = _problem("arm4", motion)
        expected = simulate(problem, arrival_order(problem.scene)).cycle_time
        assert cycles[motion] == pytest.approx(expected, abs=0.005)
    assert cycles["jerk"] != cycles["trapezoid"]
    assert main(["compare", "--sets", "1", "--planners", "sequential", "--motion", "jerk"]) == 0
