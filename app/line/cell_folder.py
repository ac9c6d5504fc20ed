"""A line run as the files of its folder: one program per robot and the cell manifest, checked first.

The command line writes these files to a folder and the browser offers them as one zip; both refuse
programs that fail the line's own collision check (`collisions`, between samples too) or the independent
cross-check (claims, collisions, totals) of app.verify.cell, so no bad cell leaves either: a bug in one
check cannot pass through the same code twice.
"""

from __future__ import annotations

import io
import json
import math
import zipfile

import numpy as np

from app.errors import SortCellError
from app.line.engine import LineRun, cell_manifest
from app.programs.format import Program, dumps_program
from app.verify import check_cell_programs
from app.world.collision import CLEARANCE_M, Body, Payload, swept_clearance
from app.world.robot import load_robot

MANIFEST_FILE = "cell.json"


class CellCheckFailed(SortCellError):
    """The robots' programs fail the cell check; `failures` says each way, one line each."""

    def __init__(self, failures: list[str]) -> None:
        super().__init__(f"the robots' programs fail the cell check: {failures[0]}")
        self.failures = failures


def program_file(robot_id: str) -> str:
    return f"{robot_id}.json"


def collisions(run: LineRun, programs: dict[str, Program]) -> list[str]:
    """The line's own check that every pair of robots keeps CLEARANCE_M apart at every instant, between
    samples too (app.world.collision.swept_clearance), carried cubes included; one line per pair that does
    not. The independent verifier checks the same with code of its own."""
    scene, ids = run.scene, [r.id for r in run.scene.robots if r.id in programs]
    M = max(len(p.t) for p in programs.values())
    sizes = {c.id: float(c.size) for c in scene.cubes}
    d = scene.conveyor.direction
    R_world_belt = np.column_stack([d, np.cross([0.0, 0.0, 1.0], d), [0.0, 0.0, 1.0]])
    sides: dict[str, tuple[Body, np.ndarray, Payload | None]] = {}
    for r in scene.robots:
        if r.id not in programs:
            continue
        robot, program = load_robot(r.model), programs[r.id]
        body = Body(robot.urdf_path, base_xyz=[float(x) for x in r.base_xyz], base_yaw=r.base_yaw,
                    joint_names=robot.joint_names, name=r.id)  # fmt: skip
        q = np.vstack([program.q, np.repeat(program.q[-1:], M - len(program.q), axis=0)])  # still once done
        size, T_frame_cube, cube = np.zeros(M), np.broadcast_to(np.eye(4), (M, 4, 4)).copy(), [""] * M
        gripped: dict[str, int] = {}
        for e in program.events:  # a cube rides on the tool, as it was gripped, until its release
            n = min(int(math.ceil(e.t / program.dt - 1e-6)), M - 1)
            if e.type == "grip":
                gripped[e.cube] = n
            elif e.cube in gripped:
                n_grip = gripped.pop(e.cube)
                T_world_tool = body.link_poses(q[n_grip])[robot.tool_frame][0]
                T_world_cube = np.eye(4)
                T_world_cube[:3, :3] = R_world_belt
                T_world_cube[:3, 3] = T_world_tool[:3, 3] - [0.0, 0.0, sizes[e.cube] / 2]
                size[n_grip:n], cube[n_grip:n] = sizes[e.cube], [e.cube] * (n - n_grip)
                T_frame_cube[n_grip:n] = np.linalg.inv(T_world_tool) @ T_world_cube
        payload = Payload(frame=robot.tool_frame, size=size, T_frame_cube=T_frame_cube, cube=tuple(cube))
        sides[r.id] = (body, q, payload if size.any() else None)
    dt = next(iter(programs.values())).dt
    lines = []
    for k, r1 in enumerate(ids):
        for r2 in ids[k + 1 :]:
            (a, q_a, p_a), (b, q_b, p_b) = sides[r1], sides[r2]
            breach = swept_clearance(a, q_a, b, q_b, clearance=CLEARANCE_M, payload_a=p_a, payload_b=p_b).breach
            if breach is not None:
                t0, t1 = breach.at * dt, breach.until * dt
                how = (f"come {breach.distance * 1e3:.1f} mm apart at t={t0:.3f} s" if t0 == t1
                       else f"cannot be shown apart from t={t0:.3f} to {t1:.3f} s")  # fmt: skip
                lines.append(f"collision: {r1} and {r2} {how} ({breach.shapes[0]} of {r1}, {breach.shapes[1]} of "
                             f"{r2}; min {CLEARANCE_M * 1e3:g} mm)")  # fmt: skip
    return lines


def cell_folder_texts(run: LineRun, programs: dict[str, Program]) -> dict[str, str]:
    """File name -> text: `r1.json`, `r2.json`, ... and `cell.json`, after both checks pass: the line's own
    (`collisions`) and the independent cross-check (claims, collisions, totals) of app.verify.cell."""
    files = {rid: program_file(rid) for rid in programs}
    manifest = cell_manifest(run, programs, files)
    failures = collisions(run, programs) or check_cell_programs(
        run.scene.data, {rid: p.to_dict() for rid, p in programs.items()}, clearance_m=CLEARANCE_M
    )
    if failures:
        raise CellCheckFailed(failures)
    texts = {files[rid]: dumps_program(p.to_dict()) + "\n" for rid, p in programs.items()}
    texts[MANIFEST_FILE] = json.dumps(manifest, indent=2) + "\n"
    return texts


def cell_folder_zip(run: LineRun, programs: dict[str, Program]) -> bytes:
    """The folder's files as one zip (the manifest last, as the folder is written), after the cross-check."""
    texts = cell_folder_texts(run, programs)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(texts, key=lambda n: n == MANIFEST_FILE):
            z.writestr(name, texts[name])
    return buf.getvalue()
