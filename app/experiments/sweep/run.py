"""`run_sweep`: every row of a spec not already finished, on an engine, with the results file kept current.

Results are rewritten atomically at most once a second while rows finish, and at the end or on Ctrl-C,
so the file on disk is always a consistent part of the sweep; rerun with the same file and the finished
rows are kept, the failed, malformed and missing ones run (all of them when the scene or a robot's folder
changed since: the file records their digests).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.experiments.sweep.engines import SweepOptions, require_ray, run_tasks
from app.experiments.sweep.results import KeptRows, load_kept_rows, results_dict
from app.experiments.sweep.rows import row_key, tasks
from app.experiments.sweep.spec import SweepSpec, check_rows

WRITE_EVERY_S = 1.0  # results are rewritten at most this often while rows finish (and at the end)


@dataclass(frozen=True, kw_only=True)
class SweepOutcome:
    """What a sweep did: its results, how many rows were kept from the file and how many ran."""

    results: dict[str, Any]
    kept: int
    ran: int
    not_done: tuple[dict[str, Any], ...] = ()  # (params, seed) of rows an interrupt left undone
    stale: str | None = None  # why the file's rows were all run again (its inputs changed), if they were
    malformed: tuple[str, ...] = ()  # the file's finished rows run again as malformed: what was wrong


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
    kept = load_kept_rows(json_path, spec) if json_path is not None else KeptRows(rows={})
    done: dict[int, dict[str, Any]] = {}
    todo: list[int] = []
    for i, t in enumerate(every):
        row = kept.rows.get(row_key(t["params"], t["seed"]))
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

    def outcome(not_done: tuple[dict[str, Any], ...] = ()) -> SweepOutcome:
        return SweepOutcome(
            results=results_dict(spec, done),
            kept=n_kept,
            ran=len(done) - n_kept,
            not_done=not_done,
            stale=kept.stale,
            malformed=kept.malformed,
        )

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
        raise SweepInterrupted(outcome(not_done=left)) from None
    write(force=True)
    return outcome()
