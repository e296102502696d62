"""Bringing a job database to the current schema with the Alembic migrations in ``migrations/``.

Every process that opens the database (API, workers, ``sph serve``, ``sph token``) calls
:func:`upgrade`; a lock (PostgreSQL advisory lock, a lock file beside a SQLite database) lets
only one of them migrate at a time. A database made by ``create_all`` before migrations existed
has the first revision's tables but no ``alembic_version``: it is stamped as that revision and
upgraded from there.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect, text

MIGRATIONS = Path(__file__).resolve().parent / "migrations"
FIRST_REVISION = "0001"
_LOCK_KEY = 7316001   # any constant: the advisory lock id of "migrating the SPH job database"
logging.getLogger("alembic").setLevel(logging.WARNING)   # its INFO lines would flood every log


class NoDatabase(RuntimeError):
    """The database does not exist (or holds no service schema) and may not be created."""


def _config(connection) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def head() -> str:
    return ScriptDirectory.from_config(_config(None)).get_current_head()


def current(connection) -> str | None:
    return MigrationContext.configure(connection).get_current_revision()


@contextlib.contextmanager
def _lock(engine):
    if engine.dialect.name == "postgresql":
        with engine.connect() as c:
            c.execute(text(f"SELECT pg_advisory_lock({_LOCK_KEY})"))
            try:
                yield
            finally:
                c.execute(text(f"SELECT pg_advisory_unlock({_LOCK_KEY})"))
                c.commit()
        return
    path = engine.url.database
    if not path or path == ":memory:":
        yield
        return
    with open(path + ".migrate-lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def upgrade(engine, create: bool = True) -> None:
    """Create or upgrade the schema to the newest revision (no-op when it is current)."""
    if not create and engine.dialect.name == "sqlite" and not Path(
            engine.url.database or "").is_file():
        raise NoDatabase(f"no job database at {engine.url.database}")
    with _lock(engine), engine.begin() as connection:
        rev = current(connection)
        if rev == head():
            return
        tables = set(inspect(connection).get_table_names())
        if rev is None and not create and "jobs" not in tables:
            raise NoDatabase(f"{engine.url.render_as_string(hide_password=True)} holds no job "
                             "database")
        cfg = _config(connection)
        if rev is None and "jobs" in tables:
            command.stamp(cfg, FIRST_REVISION)      # made by create_all before migrations
        command.upgrade(cfg, "head")
