"""Client-side helpers: small jobs, an SSE reader, waiting for states."""

from __future__ import annotations

import json
import time

import httpx

A = 0.05715


def small_job(t_end=0.1, dp=A / 10, backend="cpu", **time_overrides) -> dict:
    """A 2D dam break that runs in a few seconds on one CPU thread."""
    return {"preset": "dam_break_2d", "backend": backend, "overrides": {
        "resolution": {"dp": dp},
        "time": {"end": t_end, "probe_interval": 0.004, "output_interval": 0.02,
                 **time_overrides}}}


def read_events(client: httpx.Client, job_id: str, last_event_id: str | None = None,
                timeout: float = 300, stop_after: int | None = None) -> list[tuple]:
    """(id, event, data) of a job's SSE stream until the final status (or ``stop_after``)."""
    headers = {"Last-Event-ID": last_event_id} if last_event_id else {}
    events, cur = [], {}
    with client.stream("GET", f"/jobs/{job_id}/events", headers=headers,
                       timeout=httpx.Timeout(timeout, read=timeout)) as r:
        assert r.status_code == 200, r.read()
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if line == "":
                if "data" in cur:
                    events.append((cur.get("id"), cur.get("event", "message"),
                                   json.loads(cur["data"])))
                    if stop_after is not None and len(events) >= stop_after:
                        return events
                cur = {}
            elif line.startswith(":"):
                continue
            else:
                key, _, value = line.partition(":")
                cur[key] = value[1:] if value.startswith(" ") else value
    return events


def wait_status(client: httpx.Client, job_id: str, states, timeout=300) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/jobs/{job_id}").json()
        if job["status"] in states:
            return job
        time.sleep(0.2)
    raise TimeoutError(f"job {job_id} not in {states} after {timeout} s: {job}")


def wait_study(client: httpx.Client, study_id: str, timeout=600) -> dict:
    """The study once its status is final (completed, partial, failed, cancelled)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        study = client.get(f"/studies/{study_id}").json()
        if study["status"] in ("completed", "partial", "failed", "cancelled"):
            return study
        time.sleep(0.5)
    raise TimeoutError(f"study {study_id} not finished after {timeout} s: {study['counts']}")


def probe_events(events) -> dict[str, list[tuple[int, float, float]]]:
    """Each probe's streamed (index, t, value); a missing sample (null) reads NaN, as in result.h5."""
    out: dict[str, list] = {}
    for _, kind, data in events:
        if kind == "probe":
            value = float("nan") if data["value"] is None else data["value"]
            out.setdefault(data["probe"], []).append((data["index"], data["t"], value))
    return out


def stl_box(lo, hi) -> bytes:
    """A closed box as a binary STL (trimesh writes it)."""
    import numpy as np
    import trimesh
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = trimesh.creation.box(extents=hi - lo)
    m.apply_translation((lo + hi) / 2)
    return m.export(file_type="stl")


def mesh_case(dp=0.02) -> dict:
    """A small 3D case: a tank, a box of water and a block given as an STL mesh (in mm)."""
    import base64
    block = stl_box([300, 150, 0], [380, 250, 80])        # mm
    return {"name": "mesh_block_3d", "dimension": 3, "resolution": {"dp": dp},
            "geometry": {
                "fluid": [{"type": "box", "name": "water", "min": [0, 0, 0],
                           "max": [0.16, 0.4, 0.16]}],
                "solids": [{"type": "tank", "name": "tank", "min": [0, 0, 0],
                            "max": [0.5, 0.4, 0.3]},
                           {"type": "mesh", "name": "block", "format": "stl", "units": "mm",
                            "data": base64.b64encode(block).decode()}]},
            "physics": {"boundary": "mdbc"},
            "time": {"end": 0.05, "output_interval": 0.01, "probe_interval": 0.005},
            "probes": [{"type": "pressure", "name": "p_wall", "position": [0.49, 0.2, 0.02]},
                       {"type": "water_height", "name": "h_mid", "position": [0.25, 0.2]}]}
