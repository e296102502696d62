"""Run-time estimates before a job is queued: the engine's step count and per-particle-step cost
(``engine.estimate``), calibrated by the service's own finished jobs.

For each worker kind the cost of a particle-step comes from, in order of preference:

1. the finished jobs of that queue (the last ``RECENT``): on the CPU queue, the median ratio of
   their measured cost to the benchmark's prediction for their case scales the prediction for
   this case (that captures the workers' machines and thread counts); on the GPU queue, which
   has no benchmark figure, their median measured cost is used as it is;
2. the CPU benchmark figures (``engine.estimate``);
3. nothing: a GPU estimate stays unknown until a GPU job has finished.

The engine's run time only: compilation (seconds, once per feature set and worker) and the wait
in the queue are not included.
"""

from __future__ import annotations

import json
import os
import statistics

from sqlalchemy import select

from engine.case import case_from_dict
from engine.estimate import cpu_us_per_particle_step, steps, time_step
from server.db import SUCCEEDED, Job

RECENT = 20


def _threads(settings) -> int:
    return settings.cpu_threads or os.cpu_count() or 1


def _measured(db, queue: str) -> list[tuple[dict, float]]:
    """(case, measured us per particle-step) of the queue's last finished jobs."""
    with db.session() as s:
        rows = s.execute(select(Job.case_json, Job.timings).where(
            Job.queue == queue, Job.status == SUCCEEDED).order_by(
            Job.finished_at.desc()).limit(RECENT)).all()
    return [(json.loads(c), 1e6 / t["particle_steps_per_s"]) for c, t in rows
            if (t or {}).get("particle_steps_per_s")]


def _cpu_cost(case, settings, db) -> tuple[float, str]:
    predicted = cpu_us_per_particle_step(case, _threads(settings))
    done = _measured(db, settings.cpu_queue)
    if not done:
        return predicted, "CPU benchmark (bench/throughput.py)"
    ratio = statistics.median(
        us / cpu_us_per_particle_step(case_from_dict(c), _threads(settings)) for c, us in done)
    return predicted * ratio, f"CPU benchmark scaled by the last {len(done)} finished CPU jobs"


def _gpu_cost(settings, db) -> tuple[float | None, str]:
    done = _measured(db, settings.gpu_queue)
    if not done:
        return None, "no GPU job has finished yet (no GPU benchmark figure either)"
    return statistics.median(us for _, us in done), f"median of the last {len(done)} GPU jobs"


def estimate(case, particles: int, settings, db, t_from: float = 0.0) -> dict:
    """Steps, time step and engine run time per worker kind for ``case`` from ``t_from``."""
    n = steps(case, t_from)
    out = {"steps": n, "dt_s": time_step(case), "particles": particles,
           "particle_steps": n * particles, "workers": {}}
    for kind, (us, source) in (("cpu", _cpu_cost(case, settings, db)),
                               ("gpu", _gpu_cost(settings, db))):
        out["workers"][kind] = {"us_per_particle_step": us, "source": source,
                                "run_s": None if us is None else n * particles * us * 1e-6}
    return out
