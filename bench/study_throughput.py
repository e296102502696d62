"""Study fan-out: a 24-member study of tiny cases on 1, 2 and 4 worker processes.

Starts the real processes on this machine (the harness the service tests use): a private
redis-server as broker, result backend of the chord and event stream, the API under uvicorn,
and N Celery workers (solo pool, 1 Numba thread each). Kernels are compiled once before the
timing (a one-member warm-up study per worker count, which also fills the on-disk cache).

For each N it prints the study's wall time (POST to the final status on the client), members
per minute, and the overhead per member: the workers' time not spent inside a member's run,
``(N * wall - sum of member run times) / members``, which is queueing, claiming, setting up,
measuring and recording; and "end to table": the last member's end to the study's stored
table. On 2 cores, more than 2 workers share the cores, so their members run slower.

    .venv/bin/python bench/study_throughput.py [--members 24] [--workers 1,2,4]
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.service.harness import RedisServer, make_service, wait_until  # noqa: E402

A = 0.05715


def tiny_study(members: int) -> dict:
    """``members`` tiny dam breaks (a second or less each): DBC and mDBC over ``members/2`` end times."""
    ends = [round(0.01 + 0.001 * k, 4) for k in range(members // 2)]
    return {"name": f"{members} tiny members", "backend": "cpu",
            "base": {"preset": "dam_break_2d", "overrides": {
                "resolution": {"dp": A / 6},
                "time": {"probe_interval": 0.004, "output_interval": 0.01}}},
            "sweep": {"fields": {"time.end": ends, "physics.boundary": ["dbc", "mdbc"]}},
            "metric": {"kind": "dam_break_front"}}


def _t(s: str) -> dt.datetime:
    return dt.datetime.fromisoformat(s)


def run_study(c, body: dict) -> tuple[float, dict]:
    t0 = time.perf_counter()
    sid = c.post("/studies", json=body).json()["id"]
    study = wait_until(lambda: (s := c.get(f"/studies/{sid}").json())["status"] in (
        "completed", "partial", "failed") and s["finished_at"] and s, 1800, 0.05, "the study")
    return time.perf_counter() - t0, study


def measure(n: int, members: int) -> dict:
    folder = Path(tempfile.mkdtemp(prefix=f"sph-study-{n}-"))
    redis = RedisServer(folder)
    redis.start()
    svc = make_service(folder, redis.url, SPH_CHECKPOINT_EVERY_S=600)
    try:
        svc.start_api()
        for _ in range(n):
            svc.start_worker()
        with svc.client() as c:
            run_study(c, tiny_study(2 * n))          # warm-up: every worker compiles/loads
            wall, study = run_study(c, tiny_study(members))
            jobs = [c.get(f"/jobs/{m['job_id']}").json() for m in study["members"]]
    finally:
        svc.stop()
        redis.stop()
    runs = sum((_t(j["finished_at"]) - _t(j["started_at"])).total_seconds() for j in jobs)
    last_end = max(_t(j["finished_at"]) for j in jobs)
    return {"workers": n, "members": len(jobs), "status": study["status"], "wall_s": wall,
            "members_per_min": 60 * len(jobs) / wall,
            "mean_member_s": runs / len(jobs),
            "overhead_per_member_s": (n * wall - runs) / len(jobs),
            "end_to_table_s": (_t(study["finished_at"]) - last_end).total_seconds()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=24)
    ap.add_argument("--workers", default="1,2,4")
    args = ap.parse_args()
    print("| workers | members | status | wall [s] | members/min | member run [s] | "
          "overhead per member [s] | end to table [s] |\n|---|---|---|---|---|---|---|---|")
    for n in (int(x) for x in args.workers.split(",")):
        r = measure(n, args.members)
        print(f"| {r['workers']} | {r['members']} | {r['status']} | {r['wall_s']:.1f} | "
              f"{r['members_per_min']:.1f} | {r['mean_member_s']:.2f} | "
              f"{r['overhead_per_member_s']:.2f} | {r['end_to_table_s']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
