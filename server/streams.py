"""Ordered per-job event streams: what the SSE endpoint replays and follows.

Workers append ``status``, ``progress``, ``probe`` and ``frame`` events; clients read them back in
order from any point, identified by the stream's own entry ids (so ``Last-Event-ID`` resumes
exactly). With Redis this is a Redis Stream per job (ids like ``1718000000000-0``); embedded it is
the ``events`` table of the job database (ids are row numbers). The authoritative probe series is
the one in ``result.h5``; the stream carries the same values as they are produced.

A worker tags its events with a ``source`` (``<publisher>:<sequence>``) so that after an outage
it can find which of its events the stream holds (``last_sequence``) and publish the rest once
(``worker.publisher``).
"""

from __future__ import annotations

import json
import time
from typing import Protocol

from sqlalchemy import delete, select

from server.db import Database, Event


class EventStream(Protocol):
    def append(self, job_id: str, kind: str, data: dict) -> str: ...
    def append_many(self, job_id: str, events: list[tuple[str, dict, str]]) -> None: ...
    def last_sequence(self, job_id: str, publisher: str) -> int: ...
    def read(self, job_id: str, after: str | None, block_s: float = 0.0,
             limit: int = 1000) -> list[tuple[str, str, dict]]: ...
    def delete(self, job_id: str) -> None: ...
    def ping(self) -> bool: ...


def probe_counts(stream: EventStream, job_id: str) -> dict[str, int]:
    """Samples already published per probe (a resumed job publishes only the later ones)."""
    counts: dict[str, int] = {}
    after = None
    while True:
        batch = stream.read(job_id, after)
        if not batch:
            return counts
        for eid, kind, data in batch:
            if kind == "probe":
                counts[data["probe"]] = max(counts.get(data["probe"], 0), data["index"] + 1)
        after = batch[-1][0]


class RedisEventStream:
    def __init__(self, url: str):
        import redis
        self.r = redis.Redis.from_url(url, decode_responses=True, socket_timeout=10,
                                      socket_connect_timeout=5, health_check_interval=10)

    @staticmethod
    def key(job_id: str) -> str:
        return f"sph:events:{job_id}"

    def append(self, job_id, kind, data):
        return self.r.xadd(self.key(job_id), {"kind": kind, "data": json.dumps(data)})

    def append_many(self, job_id, events):
        """(kind, data, source) entries in one MULTI/EXEC: all of them land or none."""
        pipe = self.r.pipeline(transaction=True)
        for kind, data, source in events:
            pipe.xadd(self.key(job_id), {"kind": kind, "data": json.dumps(data), "src": source})
        pipe.execute()

    def last_sequence(self, job_id, publisher):
        """The highest sequence number of ``publisher``'s events in the stream (0: none)."""
        key, end, prefix = self.key(job_id), "+", publisher + ":"
        while entries := self.r.xrevrange(key, end, "-", count=500):
            for eid, fields in entries:
                if fields.get("src", "").startswith(prefix):
                    return int(fields["src"][len(prefix):])
            end = f"({entries[-1][0]}"
        return 0

    def read(self, job_id, after, block_s=0.0, limit=1000):
        key = self.key(job_id)
        if block_s > 0:
            res = self.r.xread({key: after or "0-0"}, count=limit, block=int(block_s * 1000))
            entries = res[0][1] if res else []
        else:
            start = f"({after}" if after else "-"
            entries = self.r.xrange(key, start, "+", count=limit)
        return [(eid, f["kind"], json.loads(f["data"])) for eid, f in entries]

    def delete(self, job_id):
        self.r.delete(self.key(job_id))

    def ping(self):
        return bool(self.r.ping())


class SqlEventStream:
    def __init__(self, db: Database, poll_s: float = 0.1):
        self.db, self.poll_s = db, poll_s

    def append(self, job_id, kind, data):
        with self.db.session() as s, s.begin():
            ev = Event(job_id=job_id, kind=kind, data=json.dumps(data))
            s.add(ev)
            s.flush()
            return str(ev.id)

    def append_many(self, job_id, events):
        with self.db.session() as s, s.begin():
            s.add_all([Event(job_id=job_id, kind=kind, data=json.dumps(data), source=source)
                       for kind, data, source in events])

    def last_sequence(self, job_id, publisher):
        prefix = publisher + ":"
        with self.db.session() as s:
            source = s.scalar(select(Event.source).where(
                Event.job_id == job_id, Event.source.startswith(prefix, autoescape=True))
                .order_by(Event.id.desc()).limit(1))
        return int(source[len(prefix):]) if source else 0

    def _fetch(self, job_id, after, limit):
        with self.db.session() as s:
            q = select(Event).where(Event.job_id == job_id)
            if after:
                q = q.where(Event.id > int(after))
            rows = s.scalars(q.order_by(Event.id).limit(limit)).all()
        return [(str(e.id), e.kind, json.loads(e.data)) for e in rows]

    def read(self, job_id, after, block_s=0.0, limit=1000):
        deadline = time.monotonic() + block_s
        while True:
            rows = self._fetch(job_id, after, limit)
            if rows or time.monotonic() >= deadline:
                return rows
            time.sleep(self.poll_s)

    def delete(self, job_id):
        with self.db.session() as s, s.begin():
            s.execute(delete(Event).where(Event.job_id == job_id))

    def ping(self):
        return self.db.ping()


def make_stream(settings, db: Database) -> EventStream:
    return RedisEventStream(settings.redis_url) if settings.redis_url else SqlEventStream(db)
