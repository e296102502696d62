"""The job database (SQLAlchemy 2): the source of truth for users, tokens, jobs and workers.

Job states, and who moves a job between them:

| state | meaning | next | can be cancelled |
| --- | --- | --- | --- |
| ``queued`` | accepted, waiting for a worker | running, cancelled | yes (at once) |
| ``running`` | a worker holds its lease and steps it | succeeded, failed, cancelled, queued | yes (the worker stops at its next step) |
| ``succeeded`` | the engine completed | - | no |
| ``failed`` | the engine diverged (verdict ``diverged``) or the job could not run | - | no |
| ``cancelled`` | stopped on request; partial results kept | - | no |

A running job whose worker stops renewing its lease goes back to ``queued`` (``attempts`` + 1)
and continues from its last checkpoint on the next worker. A continuation (``extend``,
``restart``) is a job of its own whose ``parent_id`` names the job it continues.

A study's members are ordinary jobs with ``study_id`` set (see :class:`Study`).

The schema is created and upgraded by the Alembic migrations in ``server/migrations`` (run by
:func:`server.migrate.upgrade` whenever a process opens the database), never by ``create_all``.
"""

from __future__ import annotations

import datetime as dt
import json
import uuid

from sqlalchemy import (JSON, BigInteger, Boolean, DateTime, Float, ForeignKey, Integer, String,
                        Text, UniqueConstraint, create_engine, event, select)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship, sessionmaker

QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED = (
    "queued", "running", "succeeded", "failed", "cancelled")
STATES = (QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED)
TERMINAL = (SUCCEEDED, FAILED, CANCELLED)


def now() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc).replace(tzinfo=None)


class Base(DeclarativeBase):
    pass


class User(Base):
    __tablename__ = "users"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(80), unique=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime, default=now)
    is_admin: Mapped[bool] = mapped_column(Boolean, default=False)
    quota_bytes: Mapped[int | None] = mapped_column(BigInteger, nullable=True)  # None: the default


class Token(Base):
    __tablename__ = "tokens"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    label: Mapped[str] = mapped_column(String(80), default="")
    created_at: Mapped[dt.datetime] = mapped_column(DateTime, default=now)
    revoked: Mapped[bool] = mapped_column(Boolean, default=False)
    last_used_at: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)


class Job(Base):
    __tablename__ = "jobs"
    __table_args__ = (UniqueConstraint("user_id", "idempotency_key"),)
    id: Mapped[str] = mapped_column(String(36), primary_key=True,
                                    default=lambda: str(uuid.uuid4()))
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True, default=QUEUED)
    name: Mapped[str] = mapped_column(String(80), default="")
    case_json: Mapped[str] = mapped_column(Text)
    preset: Mapped[str | None] = mapped_column(String(80), nullable=True)
    backend: Mapped[str] = mapped_column(String(8), default="cpu")
    queue: Mapped[str] = mapped_column(String(16), default="cpu")
    n_particles: Mapped[int] = mapped_column(Integer, default=0)
    t_end: Mapped[float] = mapped_column(Float, default=0.0)
    sim_time: Mapped[float] = mapped_column(Float, default=0.0)
    steps: Mapped[int] = mapped_column(Integer, default=0)
    eta_s: Mapped[float | None] = mapped_column(Float, nullable=True)
    verdict: Mapped[str | None] = mapped_column(String(16), nullable=True)
    message: Mapped[str] = mapped_column(Text, default="")
    timings: Mapped[dict] = mapped_column(JSON, default=dict)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    idempotency_key: Mapped[str | None] = mapped_column(String(200), nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime, default=now, index=True)
    enqueued_at: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)
    started_at: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)
    lease_until: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)
    worker: Mapped[str | None] = mapped_column(String(200), nullable=True)
    parent_id: Mapped[str | None] = mapped_column(String(36), nullable=True, index=True)
    continuation: Mapped[str | None] = mapped_column(String(16), nullable=True)  # extend|restart
    changes: Mapped[dict] = mapped_column(JSON, default=dict)     # fields that differ from preset
    estimate: Mapped[dict] = mapped_column(JSON, default=dict)
    storage_bytes: Mapped[int] = mapped_column(BigInteger, default=0)
    study_id: Mapped[str | None] = mapped_column(ForeignKey("studies.id"), nullable=True,
                                                 index=True)
    study_index: Mapped[int | None] = mapped_column(Integer, nullable=True)
    # A study member's measurement (engine.study.metrics), written by the worker that ran it.
    metrics: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    tag_rows: Mapped[list["JobTag"]] = relationship(lazy="selectin", order_by="JobTag.tag",
                                                    cascade="all, delete-orphan")

    @property
    def case(self) -> dict:
        return json.loads(self.case_json)

    @property
    def tags(self) -> list[str]:
        return [t.tag for t in self.tag_rows]


class Study(Base):
    """Many jobs from one base case (``spec_json``: engine.study.StudySpec). Its state is
    computed from its members' rows whenever it is read; ``finished_at`` and ``table`` are
    set when the last member ends (the chord's callback, or whoever sees it first)."""
    __tablename__ = "studies"
    id: Mapped[str] = mapped_column(String(36), primary_key=True,
                                    default=lambda: str(uuid.uuid4()))
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    name: Mapped[str] = mapped_column(String(80), default="")
    spec_json: Mapped[str] = mapped_column(Text)
    backend: Mapped[str] = mapped_column(String(8), default="cpu")
    n_members: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime, default=now, index=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime, nullable=True)
    table: Mapped[dict | None] = mapped_column(JSON, nullable=True)


class JobTag(Base):
    __tablename__ = "job_tags"
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"),
                                        primary_key=True)
    tag: Mapped[str] = mapped_column(String(40), primary_key=True, index=True)


class Event(Base):
    """The embedded live-event stream (Redis Streams in a deployment): ordered per job."""
    __tablename__ = "events"
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(String(36), index=True)
    kind: Mapped[str] = mapped_column(String(16))
    data: Mapped[str] = mapped_column(Text)
    source: Mapped[str | None] = mapped_column(String(120), nullable=True)  # publisher:sequence


class WorkerRecord(Base):
    __tablename__ = "workers"
    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    queues: Mapped[str] = mapped_column(String(200))
    device: Mapped[str] = mapped_column(String(200), default="")
    last_seen: Mapped[dt.datetime] = mapped_column(DateTime, default=now)


def make_engine(url: str):
    """An engine for ``url`` (SQLite gets WAL and a busy timeout: API and workers share it)."""
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(conn, record):
            cur = conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()
    else:
        engine = create_engine(url, pool_pre_ping=True)
    return engine


class Database:
    """An engine and its session factory for one database URL, its schema brought up to date.

    ``create=False`` refuses a database that does not exist yet (``NoDatabase``) instead of
    creating an empty one: the CLI must find the server's data, not make its own."""

    def __init__(self, url: str, create: bool = True):
        from server.migrate import upgrade
        self.url = url
        self.engine = make_engine(url)
        upgrade(self.engine, create=create)
        self.session = sessionmaker(self.engine, expire_on_commit=False)

    def ping(self) -> bool:
        with self.session() as s:
            s.execute(select(1))
        return True
