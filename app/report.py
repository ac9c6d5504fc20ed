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


# ------------------------------------------------------------------------------------ comparisons
ORDINALS = ("First", "Second", "Third", "Fourth", "Fifth", "Sixth", "Seventh", "Eighth", "Ninth", "Tenth")


def choices_table(results: list, planner: str) -> str:
    """The paper's Table 2/3 layout: per set, the colours picked in order and the total value."""
    picked = [
        [r.scene.materials[r.scene.cubes[i].material].color for i in r.results[planner].order] for r in results
    ]
    depth = max((len(p) for p in picked), default=0)
    width = max(7, *(len(c) for p in picked for c in p)) if depth else 7
    head = f"{'Choice/Set':<12}" + "".join(f"{n + 1:>{width + 1}}" for n in range(len(results)))
    lines = [f"{planner}", head]
    for k in range(depth):
        label = ORDINALS[k] if k < len(ORDINALS) else f"#{k + 1}"
        lines.append(f"{label:<12}" + "".join(f"{(p[k] if k < len(p) else '-'):>{width + 1}}" for p in picked))
    lines.append(
        f"{'Total value':<12}" + "".join(f"{_fmt(r.results[planner].value):>{width + 1}}" for r in results)
    )
    return "\n".join(lines)


def ci(half_width: float) -> str:
    """'±0.12', or 'n/a' where one scene gives no interval."""
    return "n/a" if half_width != half_width else f"±{half_width:.2f}"


def summary_table(rows: list) -> str:
    """Means with 95 % confidence intervals, ratio to the optimum, share optimal, median plan time."""
    lines = [
        f"{'planner':<11}{'mean value':>11}{'95% CI':>10}{'ratio to exact':>16}{'optimal':>9}{'median plan':>13}"
    ]
    for r in rows:
        lines.append(
            f"{r.planner:<11}{r.mean:>11.2f}{ci(r.ci95):>10}{r.mean_ratio:>16.4f}"
            f"{r.share_optimal * 100:>8.1f}%{r.median_plan_time_s * 1e3:>10.2f} ms"
        )
    return "\n".join(lines)


def comparison_dict(results: list, rows: list, *, seed: int | None) -> dict:
    """Every number of a comparison, per scene and planner, as plain JSON."""
    return {
        "format": "sortcell.compare/1",
        "seed": seed,
        "scenes": [
            {
                "name": r.scene.name,
                "source": r.scene.source,
                "cubes": len(r.scene.cubes),
                "results": {
                    p: {
                        "value": float(res.value),
                        "picked": [r.scene.cubes[i].id for i in res.order],
                        "colors": [r.scene.materials[r.scene.cubes[i].material].color for i in res.order],
                        "cycle_time_s": float(res.decoded.cycle_time),
                        "plan_time_s": float(res.plan_time_s),
                        "seed": res.seed,
                    }
                    for p, res in r.results.items()
                },
            }
            for r in results
        ],
        "summary": {
            s.planner: {
                "mean_value": s.mean,
                "ci95": None if s.ci95 != s.ci95 else s.ci95,
                "mean_ratio_to_exact": s.mean_ratio,
                "share_optimal": s.share_optimal,
                "median_plan_time_s": s.median_plan_time_s,
            }
            for s in rows
        },
    }


def plot_comparison(path, results: list, rows: list) -> None:
    """The paper's Fig. 2: a bar per planner per set, and the means; written atomically as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from app.fileio import write_atomic

    planners = [s.planner for s in rows]
    n_sets = len(results)
    show = min(n_sets, 20)  # beyond 20 sets, bars per set are unreadable: the means carry the message
    fig, ax = plt.subplots(figsize=(min(14.0, 4.0 + 0.5 * (show + 1)), 4.5))
    width = 0.8 / len(planners)
    x = np.arange(show + 1)
    for k, p in enumerate(planners):
        vals = [r.results[p].value for r in results[:show]] + [rows[k].mean]
        ax.bar(x + (k - (len(planners) - 1) / 2) * width, vals, width, label=p)
    ax.set_xticks(x, [str(n + 1) for n in range(show)] + [f"mean\n({n_sets} sets)"])
    ax.set_xlabel("set" if show == n_sets else f"set (the first {show} of {n_sets})")
    ax.set_ylabel("total value sorted")
    ax.set_title("Planners compared (bars per set, and the means)")
    ax.set_ylim(0, 1.18 * max(r.results[p].value for r in results for p in planners) + 0.5)
    ax.legend(fontsize=8, ncol=min(len(planners), 6), loc="upper center", frameon=False)
    fig.tight_layout()

    write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    plt.close(fig)


def plan_table(problem, result) -> str:
    """A plan as the user reads it: cubes in pick order, then value, cycle time and plan time."""
    scene = problem.scene
    seed = f", seed {result.seed}" if result.seed is not None else ""
    lines = [
        f"scene {scene.name}: robot {problem.robot.name}, belt {problem.speed:g} m/s, {len(scene.cubes)} cubes; "
        f"planner {result.planner}{seed}",
        f"{'#':>2}  {'cube':<6}{'colour':<8}{'material':<10}{'value':>5}  {'contact_s':>9}",
    ]
    for n, pk in enumerate(result.decoded.picks):
        cube = scene.cubes[pk.cube]
        mat = scene.materials[cube.material]
        lines.append(
            f"{n + 1:>2}  {cube.id:<6}{mat.color:<8}{cube.material:<10}{_fmt(mat.value):>5}  {pk.t_contact:>9.2f}"
        )
    lines.append(
        f"total value {_fmt(result.value)} ({len(result.decoded.picks)} of {len(scene.cubes)} cubes), "
        f"cycle time {result.decoded.cycle_time:.2f} s, plan time {result.plan_time_s * 1e3:.1f} ms"
    )
    return "\n".join(lines)
