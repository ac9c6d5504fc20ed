"""Simulated trajectories checked with yourdfpy FK and finite differences, not the planner's numbers."""

import numpy as np
import pytest
import yourdfpy

from app.planning.schedule import simulate

CASES = [(robot, seed) for robot in ("arm4", "scara4", "gantry4") for seed in (0, 1, 2, 3)]


def _fk(problem):
    robot = problem.robot
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False, build_collision_scene_graph=False)
    T_world_base = np.eye(4)
    c, s = np.cos(problem.scene.robot.base_yaw), np.sin(problem.scene.robot.base_yaw)
    T_world_base[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T_world_base[:3, 3] = problem.scene.robot.base_xyz

    def T_world_tool(q):
        urdf.update_cfg(q)
        return T_world_base @ urdf.get_transform(robot.tool_frame, robot.base_link)

    return T_world_tool


def _cube_top(scene, i, t):
    cube = scene.cubes[i]
    return cube.xyz + scene.conveyor.speed * t * scene.conveyor.direction + [0, 0, cube.size / 2]


def _random_order(problem, seed):
    return list(np.random.default_rng(seed).permutation(problem.n_cubes))


@pytest.fixture(scope="module", params=CASES, ids=[f"{r}-seed{s}" for r, s in CASES])
def sim(request, random_problem):
    robot, seed = request.param
    pr = random_problem(seed, robot=robot)
    return simulate(pr, _random_order(pr, seed))


def test_at_every_grip_the_tool_is_on_the_moving_cubes_top_face(sim):
    fk = _fk(sim.problem)
    grips = [e for e in sim.events if e.kind == "grip"]
    assert grips
    for e in grips:
        n = round(e.t / sim.dt)
        assert sim.t[n] == pytest.approx(e.t)
        assert np.linalg.norm(fk(sim.q[n])[:3, 3] - _cube_top(sim.problem.scene, e.cube, e.t)) < 2e-3


def test_during_the_grip_dwell_the_tool_follows_the_belt(sim):
    fk = _fk(sim.problem)
    for m in sim.motions:
        if m.kind == "Grip":
            for n in range(round(m.t0 / sim.dt), round(m.t1 / sim.dt) + 1):
                assert np.linalg.norm(fk(sim.q[n])[:3, 3] - _cube_top(sim.problem.scene, m.cube, sim.t[n])) < 2e-3


def test_at_every_release_the_tool_is_over_the_bin_of_the_cubes_material(sim):
    fk = _fk(sim.problem)
    scene = sim.problem.scene
    for e in (e for e in sim.events if e.kind == "release"):
        p = fk(sim.q[round(e.t / sim.dt)])[:3, 3]
        (bn,) = [b for b in scene.bins if b.material == scene.cubes[e.cube].material]
        assert np.all(np.abs(p[:2] - bn.center_xyz[:2]) <= bn.size_xyz[:2] / 2)
        assert p[2] - scene.cubes[e.cube].size > bn.top_z


def test_joint_positions_velocities_and_accelerations_stay_within_limits(sim):
    r = sim.problem.robot
    q = sim.q
    assert np.all(q >= r.q_lower - 1e-9) and np.all(q <= r.q_upper + 1e-9)
    vel = np.abs(np.diff(q, axis=0)) / sim.dt
    acc = np.abs(np.diff(q, 2, axis=0)) / sim.dt**2
    assert np.all(vel <= r.velocity_limits * (1 + 1e-6))
    assert np.all(acc <= r.acceleration_limits * (1 + 1e-6))


def test_the_trajectory_starts_at_home_and_is_uniformly_sampled(sim):
    assert np.allclose(sim.q[0], sim.problem.robot.home_q)
    assert np.allclose(np.diff(sim.t), sim.dt)
    assert sim.t[-1] == pytest.approx(sim.cycle_time, abs=sim.dt)


def test_each_cube_is_gripped_once_then_released_and_the_value_adds_up(sim):
    grips = [e.cube for e in sim.events if e.kind == "grip"]
    releases = [e.cube for e in sim.events if e.kind == "release"]
    assert grips == releases and len(set(grips)) == len(grips)
    scene = sim.problem.scene
    assert sim.value == sum(scene.materials[scene.cubes[i].material].value for i in grips)
    times = [e.t for e in sim.events]
    assert times == sorted(times)


def test_an_order_naming_a_cube_twice_skips_the_repeat(random_problem):
    pr = random_problem(0)
    sim = simulate(pr, [0, 0, 1])
    assert [pk.cube for pk in sim.decoded.picks] == [0, 1]
    assert sim.decoded.skipped == ((0, "already sorted"),)
