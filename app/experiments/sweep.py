"""Sweeps of line designs: one line run per combination of a grid of values and per seed, on a pool or on Ray.

Why one task function: `run_row` is module-level and takes only plain data (the scene as parsed JSON,
the combination's values, the seed), so the same function runs in a local process pool and as a Ray
task, and a row depends only on (params, seed): both engines give identical rows, in any worker, in any
order. Rows hold no wall times for the same reason.

Why refuse so much before running: a sweep of hours must not die on its thousandth row for a typo, so
every grid key and every value's type is checked against the scene before any row runs. A combination
that is well typed but impossible (a belt speed the scene validator refuses, a layout the line cannot
run) is a row with its error, and the other rows still run.

Results (`sortcell.sweep-results/1`) are rewritten atomically at most once a second while rows finish,
and at the end or on Ctrl-C, so the file on disk is always a consistent part of the sweep; rerun with
the same --json and the finished rows are kept, the failed and missing ones run.
"""

from __future__ import annotations

import copy
import csv
import itertools
import json
import logging
import math
import os
import socket
import statistics
import time
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from app.errors import SortCellError
from app.paths import DATA_ROOT, SCHEMAS_DIR

SPEC_FORMAT = "sortcell.sweep/1"
RESULTS_FORMAT = "sortcell.sweep-results/1"
SPEC_SCHEMA = SCHEMAS_DIR / "sweep.schema.json"
RESULTS_SCHEMA = SCHEMAS_DIR / "sweep-results.schema.json"
MAX_ROWS = 10_000  # combinations x seeds past this is a typo more often than a plan: --max-rows raises it
RUN_KEYS = ("planner", "policy", "motion")  # grid keys that are arguments of run_line, not scene fields
ROBOTS_KEY = "robots"  # a grid key: lists of robot ids, or n (the scene's first n robots)
ENGINES = ("local", "ray")
WRITE_EVERY_S = 1.0  # results are rewritten at most this often while rows finish (and at the end)
DEFAULT_PLOT_KPI = "value_per_min"
RAY_INSTALL = "pip install -e '.[ray]'"
RAY_CONNECT_TIMEOUT_S = 5.0  # a head node answers at once; ray.init itself waits minutes on a silent address


class SweepError(SortCellError):
    """A sweep spec, its grid or a sweep's options are unusable (names the key and the value)."""


# ------------------------------------------------------------------------------------------ the spec
@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A validated sweep: `data` is the spec exactly as its file has it (kept in the results)."""

    data: dict[str, Any]
    source: str  # the spec file as given
    scene_path: Path  # the line's scene file, resolved
    scene_data: dict[str, Any]  # the scene as parsed JSON (the base every combination is applied to)
    count: int | None
    duration_s: float | None
    seeds: tuple[int, ...]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]  # (key, values) in the spec's order

    @property
    def n_combinations(self) -> int:
        return math.prod(len(values) for _, values in self.grid)

    @property
    def n_rows(self) -> int:
        return self.n_combinations * len(self.seeds)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a spec file; every problem raises SweepError naming the file and the field."""
    from app.io.strict_json import read_json

    return spec_from_dict(read_json(path, SweepError), source=str(path), relative_to=Path(path).parent)


def spec_from_dict(data: Any, *, source: str = "<sweep>", relative_to: Path | None = None) -> SweepSpec:
    """Validate a spec given as parsed JSON against its schema, its scene and its grid's keys and types."""
    from app.io.strict_json import schema_error
    from app.world.scene import SceneError, load_scene

    if isinstance(data, dict) and ("count" in data) == ("duration" in data):
        raise SweepError(f"{source}: give exactly one of count (cubes fed) and duration (s of feed)")
    problem = schema_error(SPEC_SCHEMA, data)
    if problem:
        raise SweepError(f"{source}: {problem}")
    scene_path = _resolve_scene(data["scene"], relative_to)
    try:
        scene = load_scene(scene_path)
    except SceneError as exc:
        raise SweepError(f"{source}: scene: {exc}") from None
    if scene.feed is None:
        raise SweepError(f"{source}: scene: {data['scene']} has no feed: a sweep runs a fed line")
    grid = tuple((key, tuple(values)) for key, values in data["grid"].items())
    for key, values in grid:
        _check_axis(key, values, scene, source)
    return SweepSpec(
        data=data,
        source=source,
        scene_path=scene_path,
        scene_data=copy.deepcopy(scene.data),
        count=data.get("count"),
        duration_s=None if data.get("duration") is None else float(data["duration"]),
        seeds=tuple(data["seeds"]),
        grid=grid,
    )


def _resolve_scene(name: str, relative_to: Path | None) -> Path:
    """The spec's scene: relative to the spec's folder, else to the project (so scenes/line.json works)."""
    path = Path(name)
    if path.is_absolute():
        return path
    here = (relative_to or Path(".")) / path
    return here if here.exists() or not (DATA_ROOT / path).exists() else DATA_ROOT / path


def _check_axis(key: str, values: Sequence[Any], scene: Any, source: str) -> None:
    from app.io.strict_json import json_field, shown
    from app.line.policy import POLICIES
    from app.planning import PLANNER_NAMES
    from app.world.motion import MOTIONS

    where = f"{source}: {json_field(('grid', key))}"
    known = {"planner": PLANNER_NAMES, "policy": POLICIES, "motion": MOTIONS}
    if key in known:
        allowed: tuple[Any, ...] = known[key] + ((None,) if key != "planner" else ())
        for v in values:
            if not any(v is a or (isinstance(v, str) and v == a) for a in allowed):
                names = ", ".join(known[key]) + (" or null" if key != "planner" else "")
                raise SweepError(f"{where}: unknown {key} {shown(v)} (known: {names})")
        return
    if key == ROBOTS_KEY:
        ids = scene.robot_ids
        for v in values:
            if isinstance(v, int) and not isinstance(v, bool):
                if not 1 <= v <= len(ids):
                    raise SweepError(f"{where}: {v} robots: the scene has {len(ids)} ({', '.join(ids)})")
            elif isinstance(v, list) and v and all(isinstance(r, str) for r in v):
                unknown = [r for r in v if r not in ids]
                if unknown or len(set(v)) != len(v):
                    what = f"no robot {shown(unknown[0])}" if unknown else "a robot named twice"
                    raise SweepError(f"{where}: {what} (robots: {', '.join(ids)})")
            else:
                raise SweepError(
                    f"{where}: must be robot ids (a list of strings) or a count of robots, got {shown(v)}"
                )
        return
    if key == "feed.seed":
        raise SweepError(f"{where}: the stream's seed is the spec's seeds (each run's feed seed)")
    current = _lookup(scene.data, key)
    if current is _MISSING:
        raise SweepError(
            f"{where}: unknown key: not planner, policy, motion, robots or a field of the scene "
            f"(a dotted path such as conveyor.speed or feed.rate_per_s)"
        )
    for v in values:
        if not _same_kind(current, v):
            raise SweepError(f"{where}: {shown(v)} is not {_kind(current)} like the scene's {shown(current)}")


_MISSING = object()


def _lookup(data: Any, dotted: str) -> Any:
    """The value at a dotted path (conveyor.speed, robots.0.base_yaw) of parsed JSON, or _MISSING."""
    node = data
    for part in dotted.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return _MISSING
    return node


def _assign(data: Any, dotted: str, value: Any) -> None:
    *parents, last = dotted.split(".")
    node = data
    for part in parents:
        node = node[int(part)] if isinstance(node, list) else node[part]
    if isinstance(node, list):
        node[int(last)] = copy.deepcopy(value)
    else:
        node[last] = copy.deepcopy(value)


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _same_kind(current: Any, value: Any) -> bool:
    if current is None or value is None:
        return current is None or value is None
    if _is_number(current):
        return _is_number(value)
    return type(current) is type(value)


def _kind(x: Any) -> str:
    if _is_number(x):
        return "a number"
    return {str: "a string", bool: "true or false", list: "an array", dict: "an object"}.get(type(x), "null")


def _n(n: int, what: str) -> str:
    return f"{n:,} {what}" + ("" if n == 1 else "s")


def describe(spec: SweepSpec) -> str:
    """'8 rows (4 combinations x 2 seeds, 6 cubes each)'."""
    runs = _n(spec.count, "cube") if spec.count is not None else f"{spec.duration_s:g} s of feed"
    return (
        f"{_n(spec.n_rows, 'row')} ({_n(spec.n_combinations, 'combination')} x {_n(len(spec.seeds), 'seed')}, "
        f"{runs} each)"
    )


def check_rows(spec: SweepSpec, max_rows: int = MAX_ROWS) -> None:
    """Refuse, before anything runs, a spec of more rows than `max_rows` (saying how to raise it)."""
    if spec.n_rows > max_rows:
        raise SweepError(
            f"{spec.source}: {_n(spec.n_rows, 'row')} ({_n(spec.n_combinations, 'combination')} x "
            f"{_n(len(spec.seeds), 'seed')}) is more than the cap of {max_rows:,}; "
            f"raise it with --max-rows {spec.n_rows}"
        )


# ------------------------------------------------------------------------------------------ the tasks
def combinations(spec: SweepSpec) -> list[dict[str, Any]]:
    """Every combination of the grid's values, in grid order (the last key varies fastest)."""
    keys = [k for k, _ in spec.grid]
    return [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*(v for _, v in spec.grid))]


def tasks(spec: SweepSpec) -> list[dict[str, Any]]:
    """One plain, picklable task per row: grid order, then the seeds' order."""
    return [
        {
            "scene": spec.scene_data,
            "source": str(spec.scene_path),
            "relative_to": str(spec.scene_path.parent),
            "count": spec.count,
            "duration_s": spec.duration_s,
            "params": params,
            "seed": seed,
        }
        for params in combinations(spec)
        for seed in spec.seeds
    ]


def row_key(params: Mapping[str, Any], seed: int) -> str:
    """A row's identity: its combination and seed (the resume matches finished rows by it)."""
    return json.dumps([list(params.items()), seed])


def run_row(task: Mapping[str, Any]) -> dict[str, Any]:
    """One row: build the combination's scene, run the line, return its KPIs or why it could not run.

    The same function is the local pool's and Ray's task; it depends only on `task`, so it is
    deterministic per (params, seed). Returns {"params", "seed", "kpi"} or {"params", "seed", "error"}.
    """
    params, seed = dict(task["params"]), int(task["seed"])
    try:
        kpi = _line_kpi(task, params, seed)
    except SortCellError as exc:
        return {"params": params, "seed": seed, "error": str(exc)}
    except Exception as exc:  # a bug must cost one row, not the sweep; the row says what it was
        return {"params": params, "seed": seed, "error": f"internal error: {type(exc).__name__}: {exc}"}
    return {"params": params, "seed": seed, "kpi": kpi}


def _line_kpi(task: Mapping[str, Any], params: Mapping[str, Any], seed: int) -> dict[str, Any]:
    from app.line.engine import run_line
    from app.line.report import line_report
    from app.planning import DEFAULT_PLANNER
    from app.planning.problem import ProblemSettings
    from app.world.scene import scene_from_dict

    data = copy.deepcopy(task["scene"])
    for key, value in params.items():
        if key not in RUN_KEYS and key != ROBOTS_KEY:
            _assign(data, key, value)
    scene = scene_from_dict(data, source=task["source"], relative_to=Path(task["relative_to"]))
    robots = params.get(ROBOTS_KEY)
    if robots is not None:
        scene = scene.with_robots(scene.robot_ids[:robots] if isinstance(robots, int) else robots)
    policy = params.get("policy")
    if policy is not None and policy != "independent" and len(scene.robots) == 1:
        raise SweepError(f"policy {policy}: the combination has one robot (its planner sorts every cube)")
    run = run_line(
        scene,
        planner=params.get("planner") or DEFAULT_PLANNER,
        policy=policy,
        seed=seed,
        duration_s=task["duration_s"],
        count=task["count"],
        settings=ProblemSettings(motion=params.get("motion")),
    )
    return line_report(run, scene=task["source"])["kpi"]


# ------------------------------------------------------------------------------------------ engines
@dataclass(frozen=True, kw_only=True)
class SweepOptions:
    """How a sweep runs: the engine, its workers (None: every core) and, for Ray, the cluster to join."""

    engine: str = "local"
    workers: int | None = None
    address: str | None = None
    max_rows: int = MAX_ROWS

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise SweepError(f"--engine: must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        if self.workers is not None and not 1 <= self.workers <= 1024:
            raise SweepError(f"--workers: must be from 1 to 1024, got {self.workers}")
        if self.max_rows < 1:
            raise SweepError(f"--max-rows: must be at least 1, got {self.max_rows}")
        if self.address is not None and self.engine != "ray":
            raise SweepError("--address: joins a Ray cluster; give it with --engine ray")


def require_ray() -> Any:
    """The ray module, or SweepError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise SweepError(f"--engine ray: Ray is not installed; install it with {RAY_INSTALL}") from None
    return ray


def ray_host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of an explicit Ray address ("10.0.0.5:6379", "ray://head:10001"); None for "auto"/"local"."""
    rest = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return host.strip("[]"), int(port)


def check_ray_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """SweepError unless something accepts a TCP connection at an explicit address.

    ray.init blames token authentication on a closed port and waits minutes on a silent host, so the
    sweep asks first and says what it found.
    """
    host_port = ray_host_port(address)
    if host_port is None:
        return
    host, port = host_port
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except TimeoutError:
        raise SweepError(f"--address {address}: no answer from {host}:{port} within {timeout_s:g} s") from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise SweepError(f"--address {address}: nothing answers at {host}:{port} ({reason})") from None


def run_tasks(
    todo: Sequence[Mapping[str, Any]], options: SweepOptions
) -> Generator[tuple[int, dict[str, Any]], None, None]:
    """(index into `todo`, row) as each row finishes, on the engine of `options`.

    Closing the iterator (or Ctrl-C while it waits) cancels the rows not started.
    """
    if not todo:
        return
    if options.engine == "ray":
        yield from _run_ray(todo, options)
    elif options.workers == 1:  # one worker: in this process, no pool to start
        for i, task in enumerate(todo):
            yield i, run_row(task)
    else:
        yield from _run_pool(todo, options.workers or os.cpu_count() or 1)


def _run_pool(
    todo: Sequence[Mapping[str, Any]], workers: int
) -> Generator[tuple[int, dict[str, Any]], None, None]:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    import app.line.report  # noqa: F401  (forked workers inherit the line's imports instead of each paying)

    pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)))
    try:
        pending = {pool.submit(run_row, task): i for i, task in enumerate(todo)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: pending[f]):
                yield pending.pop(fut), fut.result()
    except BaseException:  # Ctrl-C or the caller stopped: rows still running are abandoned, not awaited
        workers_left = list(getattr(pool, "_processes", {}).values())  # a row can run for minutes
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in workers_left:
            proc.terminate()
        raise
    pool.shutdown(wait=True)


def _run_ray(
    todo: Sequence[Mapping[str, Any]], options: SweepOptions
) -> Generator[tuple[int, dict[str, Any]], None, None]:
    ray = require_ray()
    if options.address is not None:
        check_ray_address(options.address)
    started = not ray.is_initialized()
    try:
        if started and options.address is not None:
            ray.init(address=options.address, log_to_driver=False, logging_level=logging.WARNING)
        elif started:
            ray.init(
                num_cpus=options.workers,
                include_dashboard=False,
                log_to_driver=False,
                logging_level=logging.WARNING,
            )
    except (ConnectionError, RuntimeError, ValueError) as exc:  # no cluster there, or Ray could not start
        what = (
            f"--address {options.address}: cannot join Ray"
            if options.address
            else "--engine ray: cannot start Ray"
        )
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SweepError(f"{what}: {reason}") from None
    remote = ray.remote(run_row)
    pending = {remote.remote(task): i for i, task in enumerate(todo)}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


# ------------------------------------------------------------------------------------------ results
KpiScalar = float | int | None


def kpi_scalars(kpi: Mapping[str, Any], prefix: str = "") -> dict[str, KpiScalar]:
    """The KPI's numbers flattened in order: value, ..., per_material.metal.recovery."""
    out: dict[str, KpiScalar] = {}
    for k, v in kpi.items():
        if isinstance(v, Mapping):
            out.update(kpi_scalars(v, f"{prefix}{k}."))
        elif v is None or _is_number(v):
            out[f"{prefix}{k}"] = v
    return out


def summarise(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per combination (grid order): rows that ran, rows that failed, and per top-level KPI its mean and
    the half-width of its 95 % t-interval over the seeds (null below two values)."""
    from app.experiments.compare import t95

    by_key: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_key.setdefault(json.dumps(list(r["params"].items())), []).append(r)
    out = []
    for params in combinations(spec):
        mine = by_key.get(json.dumps(list(params.items())), [])
        ok = [r["kpi"] for r in mine if "kpi" in r]
        names = [k for k, v in (ok[0].items() if ok else ()) if v is None or _is_number(v)]
        stats: dict[str, dict[str, Any]] = {}
        for name in names:
            xs = [float(k[name]) for k in ok if k.get(name) is not None]
            mean = statistics.fmean(xs) if xs else None
            ci = t95(len(xs) - 1) * statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) >= 2 else None
            stats[name] = {"n": len(xs), "mean": mean, "ci95": ci}
        out.append({"params": params, "n": len(ok), "failed": len(mine) - len(ok), "kpi": stats})
    return out


def results_dict(spec: SweepSpec, rows_by_index: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    """`sortcell.sweep-results/1` of the rows done so far, in row order (grid order, then seed)."""
    rows = [dict(rows_by_index[i]) for i in sorted(rows_by_index)]
    return {"format": RESULTS_FORMAT, "spec": spec.data, "rows": rows, "summary": summarise(spec, rows)}


def results_schema_error(results: Any) -> str | None:
    """'field: message' where results break app/schemas/sweep-results.schema.json, or None."""
    from app.io.strict_json import schema_error

    return schema_error(RESULTS_SCHEMA, results)


def load_kept_rows(path: str | Path, spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """The finished rows (no error) of an earlier results file of the same spec, by row key.

    No file: none. A file that is not sweep results, or of another spec, is refused (it is not
    overwritten by mistake).
    """
    from app.io.strict_json import read_json

    path = Path(path)
    if not path.exists():
        return {}
    old = read_json(path, SweepError)
    problem = results_schema_error(old)
    if problem:
        raise SweepError(f"--json {path}: not sweep results to resume ({problem}); give another file")
    if old["spec"] != spec.data:
        raise SweepError(f"--json {path}: holds the results of another spec; give another file or delete it")
    return {row_key(r["params"], r["seed"]): r for r in old["rows"] if "kpi" in r}


@dataclass(frozen=True, kw_only=True)
class SweepOutcome:
    """What a sweep did: its results, how many rows were kept from the file and how many ran."""

    results: dict[str, Any]
    kept: int
    ran: int
    not_done: tuple[dict[str, Any], ...] = ()  # (params, seed) of rows an interrupt left undone


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the results written so far are consistent; `outcome` says what was left."""

    def __init__(self, outcome: SweepOutcome) -> None:
        super().__init__("sweep interrupted")
        self.outcome = outcome


def run_sweep(
    spec: SweepSpec,
    options: SweepOptions | None = None,
    *,
    json_path: str | Path | None = None,
    on_row: Callable[[int, int], None] | None = None,
) -> SweepOutcome:
    """Run every row of `spec` not already finished in `json_path` (if given), writing results as they come.

    on_row(rows done, rows in all) after each finished row. Ctrl-C writes what is done and raises
    SweepInterrupted.
    """
    from app.io.files import write_json_atomic

    options = options or SweepOptions()
    check_rows(spec, options.max_rows)
    if options.engine == "ray":
        require_ray()
    every = tasks(spec)
    kept = load_kept_rows(json_path, spec) if json_path is not None else {}
    done: dict[int, dict[str, Any]] = {}
    todo: list[int] = []
    for i, t in enumerate(every):
        row = kept.get(row_key(t["params"], t["seed"]))
        if row is not None:
            done[i] = row
        else:
            todo.append(i)
    n_kept = len(done)
    last_write = time.monotonic()

    def write(force: bool = False) -> None:
        nonlocal last_write
        if json_path is not None and (force or time.monotonic() - last_write >= WRITE_EVERY_S):
            write_json_atomic(json_path, results_dict(spec, done))
            last_write = time.monotonic()

    if on_row is not None:
        on_row(len(done), len(every))
    rows = run_tasks([every[i] for i in todo], options)
    try:
        for j, row in rows:
            done[todo[j]] = row
            write()
            if on_row is not None:
                on_row(len(done), len(every))
    except KeyboardInterrupt:
        rows.close()
        write(force=True)
        left = tuple({"params": every[i]["params"], "seed": every[i]["seed"]} for i in todo if i not in done)
        raise SweepInterrupted(
            SweepOutcome(results=results_dict(spec, done), kept=n_kept, ran=len(done) - n_kept, not_done=left)
        ) from None
    write(force=True)
    return SweepOutcome(results=results_dict(spec, done), kept=n_kept, ran=len(done) - n_kept)


# ------------------------------------------------------------------------------------------ output
def _cell(v: Any) -> str:
    if isinstance(v, list):
        return "+".join(str(x) for x in v)
    if v is None:
        return "null"
    return f"{v:g}" if isinstance(v, float) else str(v)


def summary_table(results: Mapping[str, Any], kpis: Sequence[str] = ("value", "recovery", "value_per_min")) -> str:
    """The summary as a terminal table: one line per combination, mean +- 95 % half-width per KPI."""
    from app.experiments.report import columns

    keys = list(results["spec"]["grid"])
    head = [*keys, "n", "failed", *kpis]
    body = []
    for s in results["summary"]:
        cells = [_cell(s["params"][k]) for k in keys] + [str(s["n"]), str(s["failed"])]
        for name in kpis:
            st = s["kpi"].get(name)
            if st is None or st["mean"] is None:
                cells.append("n/a")
            else:
                ci = "" if st["ci95"] is None else f" +- {st['ci95']:.3g}"
                cells.append(f"{st['mean']:.4g}{ci}")
        body.append(cells)
    return "\n".join(columns(head, body, "l" * len(keys) + "r" * (2 + len(kpis))))


def failed_rows(results: Mapping[str, Any]) -> list[str]:
    """One line per combination and error: its combination, the seeds that failed so, and the error (a
    combination the scene refuses fails the same way for every seed: one line, not one per seed)."""
    groups: dict[tuple[str, str], list[int]] = {}
    for r in results["rows"]:
        if "error" in r:
            where = ", ".join(f"{k}={_cell(v)}" for k, v in r["params"].items())
            groups.setdefault((where, r["error"]), []).append(r["seed"])
    lines = []
    for (where, error), seeds in groups.items():
        which = f"seed {seeds[0]}" if len(seeds) == 1 else "seeds " + ", ".join(str(x) for x in seeds)
        lines.append(f"{where}, {which}: {error}")
    return lines


def write_csv(path: str | Path, results: Mapping[str, Any]) -> None:
    """One line per row: the grid's keys, seed, every KPI number flattened (a.b.c), then the error."""
    from app.io.files import write_atomic

    keys = list(results["spec"]["grid"])
    names: list[str] = []
    for r in results["rows"]:
        for n in kpi_scalars(r.get("kpi", {})):
            if n not in names:
                names.append(n)

    def write(f: IO[str]) -> None:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([*keys, "seed", *names, "error"])
        for r in results["rows"]:
            flat = kpi_scalars(r.get("kpi", {}))
            w.writerow(
                [_cell(r["params"][k]) for k in keys]
                + [r["seed"]]
                + ["" if flat.get(n) is None else flat[n] for n in names]
                + [r.get("error", "")]
            )

    write_atomic(path, write)


def plot_axis_default(spec: SweepSpec) -> str:
    """The first grid key whose values are all numbers (else the first key)."""
    for key, values in spec.grid:
        if all(_is_number(v) for v in values):
            return key
    return spec.grid[0][0]


def check_plot(spec: SweepSpec, kpi: str, axis: str) -> None:
    """Refuse before running a plot of a KPI the line does not report, or along an axis the grid lacks."""
    from app.line.report import kpi as line_kpi

    known = [k for k, v in line_kpi([]).items() if not isinstance(v, dict)]
    if kpi not in known:
        raise SweepError(f"--plot-kpi: unknown KPI {kpi!r} (known: {', '.join(known)})")
    if axis not in dict(spec.grid):
        raise SweepError(f"--plot-axis: {axis!r} is not a grid key (grid: {', '.join(k for k, _ in spec.grid)})")


def plot_sweep(path: str | Path, results: Mapping[str, Any], *, kpi: str, axis: str) -> None:
    """`kpi` against `axis` as PNG: one line per combination of the other keys, 95 % intervals as bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from app.io.files import write_atomic

    axis_values = list(results["spec"]["grid"][axis])
    numeric = all(_is_number(v) for v in axis_values)
    lines: dict[str, list[tuple[Any, float, float]]] = {}
    for s in results["summary"]:
        st = s["kpi"].get(kpi)
        if st is None or st["mean"] is None:
            continue
        label = ", ".join(f"{k}={_cell(v)}" for k, v in s["params"].items() if k != axis) or kpi
        x = s["params"][axis] if numeric else axis_values.index(s["params"][axis])
        lines.setdefault(label, []).append((x, st["mean"], st["ci95"] or 0.0))
    fig, ax = plt.subplots(figsize=(8, 5))
    for label, pts in lines.items():
        pts.sort(key=lambda p: p[0])
        xs, ys, es = zip(*pts, strict=True)
        ax.errorbar(xs, ys, yerr=es, marker="o", capsize=3, label=label)
    if not numeric:
        ax.set_xticks(range(len(axis_values)), [_cell(v) for v in axis_values])
    ax.set_xlabel(axis)
    ax.set_ylabel(f"{kpi} (mean, 95 % interval over seeds)")
    spec = results["spec"]
    runs = f"{spec['count']} cubes" if "count" in spec else f"{spec['duration']:g} s of feed"
    ax.set_title(f"sweep of {spec['scene']}: {runs}, {len(spec['seeds'])} seeds per point")
    if len(lines) > 1 or next(iter(lines), kpi) != kpi:
        ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()

    def write(f: IO[bytes]) -> None:
        fig.savefig(f, format="png", dpi=110)

    try:
        write_atomic(path, write, binary=True)
    finally:
        plt.close(fig)
