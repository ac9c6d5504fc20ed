"""A cell of two robots verifies as a whole: each program alone, and claims, collisions and totals across them."""

import copy
import functools
import json
import math
import subprocess
import sys

import pytest

from app.paths import DATA_ROOT
from app.planning.problem import Problem
from app.planning.schedule import simulate
from app.programs.compile import compile_program
from app.programs.format import ProgramError
from app.verify import EXIT_INVALID, EXIT_MALFORMED, EXIT_VALID, verify_file, verify_program
from app.verify.cell import CellError, check_cell_programs, projection
from app.world.scene_file import scene_from_dict
from tests.support.independence import planner_modules_loaded_by
from tests.support.schemas import validator_for

GAP_M = 1.0  # r2 stands 1 m downstream of r1: their reaches (about 0.43 m each) never meet
PLANNER = {"name": "hand", "seed": 0, "params": {}, "plan_time_s": 0.0}
ORDERS = {"r1": ["c1", "c3", "c5"], "r2": ["c2", "c4", "c6"]}  # r1 takes every other cube, r2 the rest


def _bins(dx):
    return [
        {"material": "plastic", "center_xyz": [-0.26 + dx, 0.08, 0.03], "size_xyz": [0.1, 0.1, 0.06]},
        {"material": "wood", "center_xyz": [0.26 + dx, 0.08, 0.03], "size_xyz": [0.1, 0.1, 0.06]},
        {"material": "metal", "center_xyz": [0.22 + dx, -0.14, 0.03], "size_xyz": [0.1, 0.1, 0.06]},
    ]


def cell_scene() -> dict:
    """Two scara4 along a 2.2 m belt at 0.1 m/s, each with its own three bins; six cubes upstream."""
    materials = ["plastic", "wood", "metal"]
    cubes = [
        {"id": f"c{k + 1}", "material": materials[k % 3], "xyz": [-0.65 - 0.12 * k, 0.26 + 0.04 * (k % 2), 0.035]}
        | {"size": 0.03}
        for k in range(6)
    ]
    return {
        "format": "sortcell.scene/2",
        "name": "two-scara",
        "robots": [
            {"id": "r1", "model": "scara4", "base_xyz": [0.0, 0.0, 0.0], "base_yaw": 0.0, "bins": _bins(0.0)},
            {"id": "r2", "model": "scara4", "base_xyz": [GAP_M, 0.0, 0.0], "base_yaw": 0.0, "bins": _bins(GAP_M)},
        ],
        "conveyor": {"start_xyz": [-0.7, 0.28, 0.02], "direction": [1.0, 0.0, 0.0], "length": 2.2, "width": 0.16}
        | {"speed": 0.1},
        "materials": {
            "plastic": {"value": 1, "color": "green"},
            "wood": {"value": 2, "color": "blue"},
            "metal": {"value": 3, "color": "red"},
        },
        "cubes": cubes,
    }


@functools.cache
def _problem(robot_id: str) -> Problem:
    return Problem(scene_from_dict(projection(cell_scene(), robot_id), source=robot_id))


def _grips(sim, problem) -> dict[str, float]:
    return {problem.scene.cubes[e.cube].id: float(e.t) for e in sim.events if e.kind == "grip"}


@functools.cache
def _programs_text(orders_json: str) -> str:
    orders = json.loads(orders_json)
    sims = {rid: simulate(_problem(rid), order) for rid, order in orders.items()}
    grips = {rid: _grips(sims[rid], _problem(rid)) for rid in orders}
    programs = {}
    for rid in orders:
        taken = [{"cube": c, "robot": o, "t_grip": t} for o in orders if o != rid for c, t in grips[o].items()]
        programs[rid] = compile_program(sims[rid], planner=PLANNER, taken_elsewhere=taken).to_dict()
    return json.dumps(programs)


def cell_programs(orders: dict | None = None) -> dict[str, dict]:
    """Fresh copies of the two robots' programs (each with taken_elsewhere from the other's grips)."""
    return json.loads(_programs_text(json.dumps(orders or ORDERS)))


def manifest_of(programs: dict[str, dict]) -> dict:
    robots = [
        {
            "id": rid,
            "model": "scara4",
            "program": f"{rid}.json",
            "picked": len(p["summary"]["picked"]),
            "value": p["summary"]["total_value"],
        }
        for rid, p in programs.items()
    ]
    return {
        "format": "sortcell.cell/1",
        "scene": cell_scene(),
        "policy": "coordinated",
        "planner": "hand",
        "seed": 1,
        "clearance_m": 0.01,
        "robots": robots,
        "totals": {"picked": sum(r["picked"] for r in robots), "value": sum(r["value"] for r in robots)},
    }


def write_run(folder, programs=None, manifest=None):
    """run/r1.json, run/r2.json and run/cell.json in `folder`; the manifest's path."""
    programs = programs if programs is not None else cell_programs()
    for rid, p in programs.items():
        (folder / f"{rid}.json").write_text(json.dumps(p))
    path = folder / "cell.json"
    path.write_text(json.dumps(manifest if manifest is not None else manifest_of(programs)))
    return path


def _grip_time(program, cube):
    return next(e["t"] for e in program["events"] if e["type"] == "grip" and e["cube"] == cube)


def _approach_start(program, cube):
    return next(
        x["t"]
        for x in program["instructions"]
        if x["type"] == "MoveL" and x.get("phase") == "approach" and x["cube"] == cube
    )


# ------------------------------------------------------------------------------------------ a valid cell
def test_a_two_robot_cell_verifies_whole_and_a_program_of_it_alone_is_refused_for_its_taken_elsewhere(tmp_path):
    programs = cell_programs()
    assert [p["summary"]["picked"] for p in programs.values()] == [["c1", "c3", "c5"], ["c2", "c4", "c6"]]
    path = write_run(tmp_path, programs)
    assert verify_file(path) == (EXIT_VALID, [])
    for rid, other in (("r1", "r2"), ("r2", "r1")):
        assert verify_program(programs[rid], in_cell=True) == []  # what the manifest's check replays
        taken = ", ".join(f"{c} by {other}" for c in ORDERS[other])
        assert verify_file(tmp_path / f"{rid}.json") == (
            EXIT_INVALID,
            [
                f"taken: summary.taken_elsewhere: says other robots grip 3 of its cubes ({taken}), which a "
                "program alone cannot show, so none leaves the belt for it: verify the run's cell manifest "
                "(cell.json) instead"
            ],
        )
    assert check_cell_programs(cell_scene(), programs) == []


def test_each_program_lists_the_other_robots_grips_as_taken_elsewhere():
    programs = cell_programs()
    r1_grips = {c: _grip_time(programs["r1"], c) for c in ("c1", "c3", "c5")}
    taken = programs["r2"]["summary"]["taken_elsewhere"]
    assert taken == [{"cube": c, "robot": "r1", "t_grip": t} for c, t in r1_grips.items()]
    assert [e["cube"] for e in programs["r1"]["summary"]["taken_elsewhere"]] == ["c2", "c4", "c6"]


def test_the_manifest_follows_its_schema_and_round_trips(tmp_path):
    manifest = manifest_of(cell_programs())
    validator = validator_for("cell")
    assert list(validator.iter_errors(manifest)) == []
    path = write_run(tmp_path, manifest=manifest)
    assert json.loads(path.read_text()) == manifest
    broken = copy.deepcopy(manifest)
    broken["scene"]["robot"] = broken["scene"]["robots"][0]  # a several-robot scene has no single robot
    assert list(validator.iter_errors(broken))


def test_each_programs_scene_is_the_projection_of_the_cells_scene_for_its_robot():
    scene = cell_scene()
    mine = projection(scene, "r2")
    assert "robots" not in mine and mine["robot"] == {
        "id": "r2",
        "model": "scara4",
        "base_xyz": [1.0, 0.0, 0.0],
    } | {"base_yaw": 0.0}
    assert mine["bins"] == scene["robots"][1]["bins"] and mine["cubes"] == scene["cubes"]
    programs = cell_programs()
    programs["r2"]["scene"]["bins"][0]["center_xyz"][0] += 1e-6  # just past the 1e-9 m the scenes must agree to
    assert check_cell_programs(scene, programs) == [
        "r2: scene: bins[plastic].center_xyz: [0.740001, 0.08, 0.03] in the program, [0.74, 0.08, 0.03] in the "
        "cell's scene"
    ]
    programs = cell_programs()
    programs["r2"]["scene"]["bins"][0]["center_xyz"][0] += 1e-10  # just inside
    assert check_cell_programs(scene, programs) == []
    programs["r1"]["scene"]["robot"]["id"] = "r2"
    assert check_cell_programs(scene, programs) == ["r1: scene: robot.id is 'r2', not 'r1'"]


@pytest.mark.slow
def test_the_cli_verifies_a_cell_manifest_and_exits_1_when_tampered(tmp_path):
    path = write_run(tmp_path)

    def run():
        cmd = [sys.executable, "-m", "app", "verify", str(path)]
        return subprocess.run(cmd, capture_output=True, text=True, cwd=DATA_ROOT)

    out = run()
    assert (out.returncode, out.stdout) == (0, f"{path}: valid\n")
    manifest = json.loads(path.read_text())
    manifest["totals"]["picked"] += 1
    path.write_text(json.dumps(manifest))
    out = run()
    assert (out.returncode, out.stdout) == (1, "cell: totals.picked is 7, but the robots' picked add up to 6\n")


# ------------------------------------------------------------------------------------------- tampering
def test_the_same_program_listed_for_two_robots_fails(tmp_path):
    programs = cell_programs()
    manifest = manifest_of(programs)
    manifest["robots"][1] |= {"program": "r1.json", "picked": 3, "value": programs["r1"]["summary"]["total_value"]}
    manifest["totals"] = {"picked": 6, "value": 2 * programs["r1"]["summary"]["total_value"]}
    code, lines = verify_file(write_run(tmp_path, programs, manifest))
    assert code == EXIT_INVALID
    assert "cell: r1 and r2 list the same program file r1.json" in lines
    assert (
        "cell: c1 is gripped by r1 at t=%.3f s and by r2 at t=%.3f s" % ((_grip_time(programs["r1"], "c1"),) * 2)
        in lines
    )
    (tmp_path / "copy.json").write_text((tmp_path / "r1.json").read_text())
    manifest["robots"][1]["program"] = "copy.json"
    (tmp_path / "cell.json").write_text(json.dumps(manifest))
    code, lines = verify_file(tmp_path / "cell.json")
    assert (
        code == EXIT_INVALID and "cell: r1 and r2 list programs of identical content (r1.json, copy.json)" in lines
    )


def test_a_cube_gripped_by_two_robots_fails(tmp_path):
    programs = cell_programs({"r1": ORDERS["r1"], "r2": ["c1", *ORDERS["r2"]]})  # r2 takes c1 downstream as well
    t1, t2 = _grip_time(programs["r1"], "c1"), _grip_time(programs["r2"], "c1")
    assert t1 < t2
    code, lines = verify_file(write_run(tmp_path, programs))
    assert code == EXIT_INVALID
    assert f"cell: c1 is gripped by r1 at t={t1:.3f} s and by r2 at t={t2:.3f} s" in lines
    start = _approach_start(programs["r2"], "c1")
    assert f"cell: r2 starts an approach onto c1 at t={start:.3f} s, after r1 gripped it at t={t1:.3f} s" in lines
    assert (
        f"r2: taken: summary.taken_elsewhere[0] (c1 by r1 at t={t1:.3f} s): this program grips c1 too, at "
        f"t={t2:.3f} s" in lines
    )


def test_an_approach_onto_a_cube_is_refused_from_the_moment_another_robot_gripped_it():
    start = _approach_start(cell_programs()["r2"], "c2")
    for t_grip, late in ((start, True), (start + 2e-6, False)):  # r1 "grips" c2 as r2's approach starts, or after
        programs = cell_programs()
        programs["r1"]["events"].append({"type": "grip", "t": t_grip, "cube": "c2"})
        lines = check_cell_programs(cell_scene(), programs)
        line = f"cell: r2 starts an approach onto c2 at t={start:.3f} s, after r1 gripped it at t={t_grip:.3f} s"
        assert (line in lines) is late
        assert any(x.startswith("cell: c2 is gripped by r1 at ") for x in lines)


@pytest.mark.slow
def test_a_summary_or_total_that_does_not_add_up_fails(tmp_path):
    programs = cell_programs()
    value_r1 = programs["r1"]["summary"]["total_value"]
    for tamper, expected in (
        (lambda m: m["totals"].update(value=m["totals"]["value"] + 1e-8), "cell: totals.value is"),
        (lambda m: m["robots"][0].update(picked=2), "cell: robots[0] (r1).picked is 2, but its program picks 3"),
        (lambda m: m["robots"][0].update(value=value_r1 + 1), f"cell: robots[0] (r1).value is {value_r1 + 1:g}"),
        (
            lambda m: m["robots"][1].update(model="arm4"),
            "cell: robots[1] (r2).model is 'arm4', but the scene's robot",
        ),
    ):
        manifest = manifest_of(programs)
        tamper(manifest)
        code, lines = verify_file(write_run(tmp_path, programs, manifest))
        assert code == EXIT_INVALID and any(line.startswith(expected) for line in lines), lines
    manifest = manifest_of(programs)
    manifest["totals"]["value"] += 1e-10  # within the 1e-9 points a sum may differ by
    assert verify_file(write_run(tmp_path, programs, manifest)) == (EXIT_VALID, [])


def test_a_taken_elsewhere_that_disagrees_with_the_other_robots_grips_fails():
    scene = cell_scene()
    t_c2 = _grip_time(cell_programs()["r2"], "c2")
    for delta, fails in ((1e-7, False), (1e-5, True)):  # within and past the 1e-6 s event times agree to
        programs = cell_programs()
        programs["r1"]["summary"]["taken_elsewhere"][0]["t_grip"] += delta
        expected = [
            f"cell: r1: summary.taken_elsewhere has r2 grip c2 at t={t_c2 + delta:.3f} s, but r2 grips it at "
            f"t={t_c2:.3f} s"
        ]
        assert check_cell_programs(scene, programs) == (expected if fails else [])
    programs = cell_programs()
    del programs["r1"]["summary"]["taken_elsewhere"][0]
    assert check_cell_programs(scene, programs) == [
        f"cell: r1: summary.taken_elsewhere misses c2, gripped by r2 at t={t_c2:.3f} s"
    ]
    programs = cell_programs()
    programs["r2"]["summary"]["taken_elsewhere"].append({"cube": "c2", "robot": "r2", "t_grip": 1.0})
    programs["r1"]["summary"]["taken_elsewhere"].append({"cube": "c1", "robot": "r2", "t_grip": 1.0})
    assert check_cell_programs(scene, programs) == [
        "cell: r1: summary.taken_elsewhere says r2 grips c1, but r2 never does",
        "cell: r2: summary.taken_elsewhere says r2 grips c2, but r2 never does",
    ]


# ------------------------------------------------------------------------------------------- collisions
def _placed(programs, scene, x, yaw=0.0):
    """r2 moved to (x, 0, 0) turned by yaw, in the cell's scene and in r2's program alike."""
    for node in (scene["robots"][1], programs["r2"]["scene"]["robot"], programs["r2"]["robot"]):
        node["base_xyz"], node["base_yaw"] = [x, 0.0, 0.0], yaw
    return programs, scene


def test_a_second_robots_base_shifted_into_the_first_is_a_planted_collision(tmp_path):
    programs, scene = _placed(cell_programs(), cell_scene(), 0.3)
    lines = check_cell_programs(scene, programs)
    assert len(lines) == 1 and lines[0].startswith("collision: r1 and r2 come ")
    assert " mm apart at t=" in lines[0] and " of r1, " in lines[0] and " of r2; min 10 mm)" in lines[0]
    manifest = manifest_of(programs) | {"scene": scene}
    code, lines = verify_file(write_run(tmp_path, programs, manifest))
    assert code == EXIT_INVALID and any(line.startswith("collision: r1 and r2 come ") for line in lines)


@pytest.mark.parametrize("extra, collides", [(+1e-4, False), (-1e-4, True)])
def test_two_robots_just_inside_or_just_past_the_10_mm_clearance(extra, collides):
    # both robots hold every joint at 0 and face each other: their tips (scara4: 225 + 175 mm links, a 30 mm
    # tip cylinder) are the gap between the bases less 2 x 430 mm apart
    gap = 2 * (0.225 + 0.175 + 0.030) + 0.010 + extra
    programs, scene = _placed(cell_programs(), cell_scene(), gap, math.pi)
    for p in programs.values():
        p["trajectory"]["q"] = [[0.0, 0.0, 0.0, 0.0]]
        p["trajectory"]["t"] = [0.0]
    lines = check_cell_programs(scene, programs)
    if collides:
        assert lines == [
            "collision: r1 and r2 come 9.9 mm apart at t=0.00 s (link2:cylinder2 of r1, link2:cylinder2 of r2; "
            "min 10 mm)"
        ]
    else:
        assert lines == []


def test_a_robot_holds_its_last_pose_after_its_program_ends():
    gap = 2 * (0.225 + 0.175 + 0.030) - 0.005  # 5 mm of overlap when both arms point at each other
    programs, scene = _placed(cell_programs(), cell_scene(), gap, math.pi)
    for node in (scene["robots"][0], programs["r1"]["scene"]["robot"], programs["r1"]["robot"]):
        node["base_yaw"] = -0.5  # r1 points at r2 with its shoulder at +0.5 rad, not at 0
    programs["r1"]["trajectory"]["q"] = [[0.0, 1.5, 0.0, 0.0]] * 5 + [[0.5, 0.0, 0.0, 0.0]]  # ends pointing at r2
    programs["r2"]["trajectory"]["q"] = [[0.0, 1.5, 0.0, 0.0]] * 9 + [[0.0, 0.0, 0.0, 0.0]]  # gets there later
    dt = programs["r1"]["trajectory"]["dt"]
    lines = check_cell_programs(scene, programs)
    assert len(lines) == 1 and lines[0].startswith(f"collision: r1 and r2 come -5.0 mm apart at t={9 * dt:.2f} s")


def test_programs_sampled_at_different_dt_are_refused_in_one_line():
    programs = cell_programs()
    assert programs["r1"]["trajectory"]["dt"] == 0.01
    programs["r2"]["trajectory"]["dt"] = 0.02
    assert check_cell_programs(cell_scene(), programs) == [
        "collision: the programs sample their trajectories at different dt (r1 0.01 s, r2 0.02 s): cannot compare"
    ]


# --------------------------------------------------------------------------- one program, cubes taken elsewhere
def test_a_program_that_grips_or_approaches_a_cube_taken_elsewhere_fails_in_its_cell():
    program = cell_programs()["r2"]
    start = _approach_start(program, "c2")
    for t_grip, approach_late in ((start, True), (start + 2e-6, False)):  # at the approach's start, or just after
        data = copy.deepcopy(program)
        data["summary"]["taken_elsewhere"].append({"cube": "c2", "robot": "r1", "t_grip": t_grip})
        where = f"summary.taken_elsewhere[3] (c2 by r1 at t={t_grip:.3f} s)"
        lines = verify_program(data, in_cell=True)
        assert f"taken: {where}: this program grips c2 too, at t={_grip_time(program, 'c2'):.3f} s" in lines
        late = [line for line in lines if "starts an approach onto c2" in line]
        assert late == (
            [
                f"taken: {where}: instructions[{_index_of_approach(data, 'c2')}] starts an approach onto c2 at "
                f"t={start:.3f} s, after r1 gripped it"
            ]
            if approach_late
            else []
        )


def _index_of_approach(program, cube):
    return next(
        k
        for k, x in enumerate(program["instructions"])
        if x["type"] == "MoveL" and x.get("phase") == "approach" and x["cube"] == cube
    )


def test_a_cube_taken_elsewhere_leaves_the_belt_at_its_t_grip():
    # a ghost cube around c1, 5 mm taller: r1 coming down onto c1 dips into it, unless another robot took it first
    program = cell_programs()["r1"]
    c1 = next(c for c in program["scene"]["cubes"] if c["id"] == "c1")
    program["scene"]["cubes"].append(
        {"id": "ghost", "material": "metal", "xyz": c1["xyz"], "size": c1["size"] + 0.01}
    )
    lines = verify_program(program, in_cell=True)
    assert len(lines) == 1 and "below the top face of cube ghost" in lines[0]
    start = _approach_start(program, "c1")
    for t_grip, dips in ((start, False), (_grip_time(program, "c1") + 0.1, True)):
        data = copy.deepcopy(program)
        data["summary"]["taken_elsewhere"].append({"cube": "ghost", "robot": "r2", "t_grip": t_grip})
        assert (verify_program(data, in_cell=True) != []) is dips
        alone = verify_program(data)  # alone, no entry takes a cube off the belt
        assert [x.split(":")[0] for x in alone] == ["taken", "clearance"] and "cube ghost" in alone[1], alone


def test_a_taken_elsewhere_entry_must_name_another_robot_once():
    program = cell_programs()["r1"]
    program["summary"]["taken_elsewhere"].append(dict(program["summary"]["taken_elsewhere"][0]))
    program["summary"]["taken_elsewhere"].append({"cube": "c1", "robot": "r1", "t_grip": 1.0})
    lines = verify_program(program, in_cell=True)
    assert any("c2 is listed a second time" in line for line in lines)
    assert any("r1 is this program's own robot" in line for line in lines)


def test_compile_program_refuses_a_malformed_taken_elsewhere():
    sim = simulate(_problem("r1"), ORDERS["r1"])
    for bad, field in (
        ([{"cube": "c2", "robot": "r2"}], "taken_elsewhere[0]"),
        ([{"cube": "c2", "robot": "r2", "t_grip": math.nan}], "taken_elsewhere[0].t_grip"),
        ([{"cube": "", "robot": "r2", "t_grip": 1.0}], "taken_elsewhere[0].cube"),
    ):
        with pytest.raises(ProgramError, match=field.replace("[", r"\[").replace("]", r"\]")):
            compile_program(sim, planner=PLANNER, taken_elsewhere=bad)
    assert "taken_elsewhere" not in compile_program(sim, planner=PLANNER).to_dict()["summary"]


# ---------------------------------------------------------------------------------------------- malformed
@pytest.mark.parametrize(
    "tamper, message",
    [
        (lambda m: m["robots"][1].update(id="r1"), "robots[1].id: duplicate robot id 'r1'"),
        (lambda m: m["robots"][0].update(program="/tmp/r1.json"), "robots[0].program: '/tmp/r1.json' must be"),
        (lambda m: m["robots"][0].update(program="../r1.json"), "robots[0].program: '../r1.json' must be"),
        (lambda m: m["robots"][0].update(program="missing.json"), "missing.json"),
        (lambda m: m["scene"]["robots"][1].update(id="r1"), "scene: robots[1].id: duplicate robot id 'r1'"),
        (lambda m: m["robots"].pop(), "robots: ids ['r1'] are not the scene's robots ['r1', 'r2']"),
        (lambda m: m.update(clearance_m=-1), "clearance_m"),
    ],
)
def test_a_malformed_manifest_exits_2_in_one_line(tmp_path, tamper, message):
    programs = cell_programs()
    manifest = manifest_of(programs)
    tamper(manifest)
    code, lines = verify_file(write_run(tmp_path, programs, manifest))
    assert code == EXIT_MALFORMED and len(lines) == 1 and message in lines[0], lines


def test_check_cell_programs_wants_a_program_for_every_robot_of_the_scene():
    programs = cell_programs()
    del programs["r2"]
    with pytest.raises(CellError, match=r"programs: robots \['r1'\] are not the scene's robots"):
        check_cell_programs(cell_scene(), programs)


@pytest.mark.slow
def test_the_cell_checks_import_nothing_of_the_planner_nor_its_model_of_the_world():
    assert planner_modules_loaded_by("app.verify.cell", "app.verify.distance", "app.verify.files") == []


def test_a_cell_manifest_verifies_against_the_scene_file_of_its_cell(tmp_path):
    path = write_run(tmp_path)
    real = tmp_path / "two-scara.json"
    real.write_text(json.dumps(cell_scene()))
    assert verify_file(path, scene=real) == (EXIT_VALID, [])
    moved = cell_scene()
    moved["robots"][1]["bins"][2]["center_xyz"][1] -= 0.01  # r2's metal bin
    real.write_text(json.dumps(moved))
    code, lines = verify_file(path, scene=real)
    assert (code, lines) == (
        EXIT_INVALID,
        [
            "r2: scene: bins[metal].center_xyz: [1.22, -0.14, 0.03] in the program, [1.22, -0.15, 0.03] in "
            f"{real} (robot r2)"
        ],
    )


@pytest.mark.parametrize("carried, expected", [(False, []), (True, ["3.0 mm", "carried cube big (120 mm) of r1"])])
def test_a_cube_a_robot_carries_is_part_of_its_body(carried, expected):
    # both arms at zero face each other 15 mm apart; r1's tool (x 0.4 m, z 0.175 m) carries a 120 mm cube whose
    # side (x 0.46 m) comes 475 - 12 - 460 = 3 mm from r2's suction cup (radius 12 mm, bottom at z 0.175 m)
    programs, scene = _placed(cell_programs(), cell_scene(), 2 * (0.225 + 0.175 + 0.030) + 0.015, math.pi)
    big = {"id": "big", "material": "metal", "xyz": [-0.6, 0.28, 0.08], "size": 0.12}
    for node in (scene, programs["r1"]["scene"], programs["r2"]["scene"]):
        node["cubes"].append(dict(big))
    for p in programs.values():
        p["trajectory"]["q"] = [[0.0, 0.0, 0.0, 0.0]] * 3
        p["events"] = []
    if carried:
        programs["r1"]["events"] = [
            {"type": "grip", "t": 0.0, "cube": "big"},
            {"type": "release", "t": 0.02, "cube": "big", "bin": "metal"},
        ]
    programs["r1"]["summary"]["taken_elsewhere"] = []
    programs["r2"]["summary"]["taken_elsewhere"] = (
        [{"cube": "big", "robot": "r1", "t_grip": 0.0}] if carried else []
    )
    lines = check_cell_programs(scene, programs)
    assert len(lines) == len(expected[:1])
    assert all(text in lines[0] for text in expected)


def test_a_manifest_asking_for_less_than_the_cells_clearance_is_refused_and_checked_at_10_mm(tmp_path):
    programs = cell_programs()
    manifest = manifest_of(programs)
    manifest["clearance_m"] = 0.005
    code, lines = verify_file(write_run(tmp_path, programs, manifest))
    assert code == EXIT_INVALID
    assert "cell: clearance_m is 5 mm, below the 10 mm robots keep" in "\n".join(lines), lines
