"""Plain-text reports: schedules and tables for the terminal."""

from __future__ import annotations

from app.simulate import Simulation


def _fmt(x: float) -> str:
    return f"{x:g}" if float(x).is_integer() else f"{x:.2f}"


def schedule_table(sim: Simulation, order: list[str] | None = None) -> str:
    """The schedule of a simulated cycle as a table: one row per cube in the order given."""
    pr = sim.problem
    scene = pr.scene
    lines = [
        f"scene {scene.name}: robot {pr.robot.name}, belt {pr.speed:g} m/s, {len(scene.cubes)} cubes",
        f"{'#':>2}  {'cube':<6}{'material':<10}{'colour':<8}{'value':>5}  {'contact_s':>9}  {'release_s':>9}  "
        f"{'bin':<9}status",
    ]
    by_cube = {pk.cube: (n + 1, pk) for n, pk in enumerate(sim.decoded.picks)}
    why = dict(sim.decoded.skipped)
    ids = order if order is not None else [scene.cubes[pk.cube].id for pk in sim.decoded.picks]
    shown: set[int] = set()
    for cid in ids:
        i = scene.cube_index(cid)
        cube = scene.cubes[i]
        mat = scene.materials[cube.material]
        if i in by_cube and i not in shown:
            n, pk = by_cube[i]
            lines.append(
                f"{n:>2}  {cube.id:<6}{cube.material:<10}{mat.color:<8}{_fmt(mat.value):>5}  "
                f"{pk.t_contact:>9.2f}  {pk.t_release:>9.2f}  {scene.bins[pr.cube_bin[i]].material:<9}sorted"
            )
            shown.add(i)
        else:
            reason = "already sorted" if i in shown else why.get(i, "not in the plan")
            lines.append(
                f"{'-':>2}  {cube.id:<6}{cube.material:<10}{mat.color:<8}{_fmt(mat.value):>5}  "
                f"{'':>9}  {'':>9}  {'':<9}skipped: {reason}"
            )
    n_sorted = len(sim.decoded.picks)
    lines.append(
        f"total value {_fmt(sim.value)} ({n_sorted} of {len(scene.cubes)} cubes sorted), "
        f"cycle time {sim.cycle_time:.2f} s"
    )
    return "\n".join(lines)
