"""``sph study FILE``: a study on this machine (members side by side) or on a service.

Locally the members run ``--workers`` at a time under ``--out`` (default ``./study-<name>``);
with ``--service URL --token T`` they are submitted as one study and run by the service's
workers. Either way the table is printed as it fills and ``study.json``, ``study.csv``,
``study.md`` and ``study.png`` end up in ``--out``. Exit status: 0 when every member was
measured, 1 when some were not (partial, failed, cancelled), 2 when the study is refused.
"""

from __future__ import annotations

import json
import re
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import yaml

FINAL = ("completed", "partial", "failed", "cancelled")


def _spec_data(path: str) -> dict:
    text = Path(path).read_text()
    return json.loads(text) if path.endswith(".json") else yaml.safe_load(text)


def _out(args, name: str) -> Path:
    return Path(args.out or f"study-{re.sub(r'[^A-Za-z0-9_.-]+', '_', name)}")


def _print_row(row: dict) -> None:
    """One line per finished member; the errors are the raw measurement (a convergence
    member's difference from the finest run only exists once the finest has run)."""
    figures = row.get("measured") or row.get("errors") or {}
    errors = ", ".join(f"{k} {v:.4g}" for k, v in figures.items()
                       if isinstance(v, (int, float)))
    cost = f"{row['run_time_s']:.2f} s" if row.get("run_time_s") else "-"
    note = errors or row.get("metric_error") or row.get("message") or ""
    print(f"  #{row['index']:<3d} {row['label']:40s} {row['status']:9s} "
          f"{row.get('particles') or 0:>9,} particles, {cost}: {note}", flush=True)


def run_here(args, data: dict) -> int:
    from pydantic import ValidationError

    from engine.case import CaseError, errors_from_validation
    from engine.study import StudySpec
    from engine.study.local import run_local
    try:
        spec = StudySpec.model_validate(data)
        out = _out(args, spec.name)
        print(f"study {spec.name!r}: {spec.sweep.size} members, {args.workers} at a time, "
              f"in {out}")
        table = run_local(spec, out, args.workers, args.threads, on_row=_print_row)
    except (ValidationError, CaseError) as exc:
        errors = errors_from_validation(exc) if isinstance(exc, ValidationError) else exc.errors
        print("the study is not valid:", file=sys.stderr)
        for e in errors:
            print(f"  {e['field']}: {e['message']}", file=sys.stderr)
        return 2
    return _summary(table, out)


def _summary(table: dict, out: Path) -> int:
    from engine.study import markdown
    print(markdown(table))
    print(f"{table['status']}: table and plot in {out}/study.{{json,csv,md,png}}")
    return 0 if table["status"] == "completed" else 1


class Client:
    def __init__(self, url: str, token: str):
        self.base, self.token = url.rstrip("/") + "/api/v1", token

    def call(self, method: str, path: str, body: dict | None = None) -> bytes:
        req = urllib.request.Request(self.base + path, method=method, data=None if body is None
                                     else json.dumps(body).encode(), headers={
                                         "Authorization": f"Bearer {self.token}",
                                         "Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.read()

    def json(self, method: str, path: str, body: dict | None = None) -> dict:
        return json.loads(self.call(method, path, body))


def run_on_service(args, data: dict) -> int:
    from engine.study import csv_text, markdown
    client = Client(args.service, args.token or "")
    try:
        study = client.json("POST", "/studies", data)
    except urllib.error.HTTPError as exc:
        detail = json.loads(exc.read() or b"{}").get("detail", exc.reason)
        print(f"the study was refused ({exc.code}):", file=sys.stderr)
        for e in detail if isinstance(detail, list) else [{"field": "study", "message": detail}]:
            print(f"  {e['field']}: {e['message']}", file=sys.stderr)
        return 2
    print(f"study {study['id']} on {args.service}: {study['counts']['total']} members")
    shown: set[int] = set()
    while True:
        for row in study["table"]["rows"]:
            if row["index"] not in shown and row["status"] in ("succeeded", "failed",
                                                                "cancelled"):
                shown.add(row["index"])
                _print_row(row)
        if study["status"] in FINAL:
            break
        time.sleep(args.poll)
        study = client.json("GET", f"/studies/{study['id']}")
    out = _out(args, study["name"])
    out.mkdir(parents=True, exist_ok=True)
    table = {**study["table"], "status": study["status"], "id": study["id"]}
    (out / "study.json").write_text(json.dumps(table, indent=1))
    (out / "study.csv").write_text(csv_text(table))
    (out / "study.md").write_text(markdown(table))
    (out / "study.png").write_bytes(client.call("GET", f"/studies/{study['id']}/plot.png"))
    return _summary(table, out)


def cmd_study(args) -> int:
    data = _spec_data(args.file)
    if args.service:
        return run_on_service(args, data)
    return run_here(args, data)


def register(sub) -> None:
    s = sub.add_parser("study", help="run a study (a base case over a sweep, each member "
                                     "measured: error against run time) here or on a service")
    s.add_argument("file", help="study file (YAML or JSON)")
    s.add_argument("--out", help="folder for the members and the table (default "
                                 "./study-NAME)")
    s.add_argument("--workers", type=int, default=1, help="members run at a time here (1)")
    s.add_argument("--threads", type=int, help="CPU threads per member (default: the cores "
                                               "shared out between the workers)")
    s.add_argument("--service", metavar="URL", help="submit to this service instead")
    s.add_argument("--token", help="API token for --service")
    s.add_argument("--poll", type=float, default=2.0, help="seconds between status reads")
    s.set_defaults(func=cmd_study)
