"""Running a study on this machine: its members side by side in worker processes.

Each member runs in ``OUT/member-<i>/`` like ``sph run``; the table (``study.json``,
``study.csv``, ``study.md``) and the plot (``study.png``) are written to ``OUT`` when the last
member ends. The CPU's cores are split between the processes (``threads`` each), so members
running together do not fight over them.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from engine.study.members import expand, validate_members
from engine.study.metrics import measure_folder
from engine.study.spec import StudySpec
from engine.study.table import (build_table, csv_text, markdown, member_row, plot_png,
                                study_status)


def _run_member(spec_json: str, index: int, values: dict, case: dict, folder: str,
                threads: int | None, backend: str) -> dict:
    from engine.case import case_from_dict
    from engine.run import Simulation
    spec = StudySpec.model_validate_json(spec_json)
    report = Simulation(case_from_dict(case), folder, backend, threads=threads).run()
    status = "succeeded" if report.verdict == "completed" else "failed"
    got = measure_folder(spec.metric, Path(folder), status == "succeeded")
    return member_row(index, values, status, report.verdict, report.message, **got)


def run_local(spec: StudySpec, out: Path, workers: int = 1, threads: int | None = None,
              max_particles: int = 50_000_000, on_row=None) -> dict:
    """Run every member (``workers`` at a time), then write and return the table."""
    out = Path(out)
    members = expand(spec)
    validate_members(members, max_particles)
    threads = threads or max(1, (os.cpu_count() or 1) // workers)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    # Spawned, not forked: a process that has run Numba's parallel loops (OpenMP) cannot
    # fork safely, and a library caller may have.
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(_run_member, spec.model_dump_json(), m.index, m.values, m.case,
                               str(out / f"member-{m.index}"), threads, spec.backend)
                   for m in members]
        for f in as_completed(futures):
            rows.append(f.result())
            if on_row:
                on_row(rows[-1])
    rows.sort(key=lambda r: r["index"])
    table = build_table(spec, rows)
    table["status"] = study_status(table["rows"])
    write_outputs(table, out)
    return table


def write_outputs(table: dict, out: Path) -> None:
    (out / "study.json").write_text(json.dumps(table, indent=1, default=str))
    (out / "study.csv").write_text(csv_text(table))
    (out / "study.md").write_text(markdown(table))
    (out / "study.png").write_bytes(plot_png(table))
