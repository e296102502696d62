"""Running the service, with real processes: one copy of a job's frames, a 413 the client can
read, `sph token` pointed at the server's data, and schema migrations from an empty database
and from the schema before migrations (SQLite and PostgreSQL)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import zipfile

import h5py
import httpx
import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import create_engine, inspect, text

from server import migrate
from server.db import Base, Database
from tests.service.harness import ROOT
from tests.service.helpers import small_job, wait_status


def test_a_finished_job_keeps_one_copy_of_its_frames(embedded_service):
    svc = embedded_service
    svc.start_worker()
    with svc.client() as c:
        job = c.post("/jobs", json=small_job(t_end=0.1)).json()
        done = wait_status(c, job["id"], {"succeeded", "failed"}, 300)
        assert done["status"] == "succeeded", done
        folder = svc.folder / "data" / "jobs" / job["id"] / "attempt-1"
        assert not (folder / "frames").exists() and not (folder / "vtk").exists()
        assert not list(folder.rglob("*.zip"))
        with h5py.File(folder / "result.h5") as f:
            n = len(f["frames"])
        assert [fr["index"] for fr in c.get(f"/jobs/{job['id']}/frames").json()] == list(range(n))
        assert c.get(f"/jobs/{job['id']}/frames/{n - 1}").json()["index"] == n - 1
        files = {f["name"]: f for f in c.get(f"/jobs/{job['id']}/files").json()}
        assert files["vtk.zip"]["size"] is None                # built on request
        z = zipfile.ZipFile(io.BytesIO(c.get(f"/jobs/{job['id']}/files/vtk.zip").content))
        assert sum(name.endswith(".vtp") for name in z.namelist()) == 2 * n
        assert not list(folder.rglob("*.zip"))                 # and not kept
        on_disk = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
        assert done["storage_bytes"] == on_disk
        assert c.get("/me").json()["used_bytes"] == on_disk


def test_an_over_large_body_gets_a_413_the_client_reads(embedded_service):
    body = b'{"preset": "' + b"x" * 33_000_000 + b'"}'    # 33 MB, the limit is 32 MB
    with svc_client(embedded_service) as c:
        r = c.post("/jobs", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and "SPH_MAX_BODY_BYTES" in r.json()["detail"]


def svc_client(svc):
    return httpx.Client(base_url=svc.url + "/api/v1", timeout=30,
                        headers={"Authorization": f"Bearer {svc.token}"})


def _sph(args, cwd, env=None):
    return subprocess.run([sys.executable, "-m", "engine.cli", *args], cwd=cwd, text=True,
                          capture_output=True, env={**os.environ, **(env or {}),
                                                    "PYTHONPATH": str(ROOT)})


def test_sph_token_finds_the_servers_data_and_never_makes_a_database(embedded_service,
                                                                     tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: "" for k in os.environ if k.startswith("SPH_")}
    r = _sph(["token", "create", "--user", "dave"], elsewhere, env)
    assert r.returncode == 2 and "--data" in r.stderr and "no job database" in r.stderr
    assert list(elsewhere.iterdir()) == []                 # nothing created
    data = embedded_service.env["SPH_DATA_DIR"]
    r = _sph(["token", "create", "--user", "dave", "--label", "cli", "--data", data],
             elsewhere, env)
    assert r.returncode == 0, r.stderr
    token = r.stdout.strip()
    with httpx.Client(base_url=embedded_service.url + "/api/v1") as c:
        assert c.get("/me", headers={"Authorization": f"Bearer {token}"}).json()["name"] == "dave"
    listed = _sph(["token", "list", "--data", data], elsewhere, env).stdout
    assert "dave" in listed and "cli" in listed and "alice" in listed


def _seed_first_revision(url):
    """A database as the service made it before migrations: the first revision's tables (made
    by create_all then), no alembic_version, one user, token and job."""
    engine = create_engine(url)
    with engine.begin() as conn:
        cfg = migrate._config(conn)
        migrate.command.upgrade(cfg, migrate.FIRST_REVISION)
        conn.execute(text("DROP TABLE alembic_version"))
        conn.execute(text("INSERT INTO users (id, name, created_at) VALUES "
                          "(1, 'old', '2026-01-01')"))
        conn.execute(text("INSERT INTO jobs (id, user_id, status, name, case_json, backend, "
                          "queue, n_particles, t_end, sim_time, steps, message, timings, "
                          "attempts, cancel_requested, created_at) VALUES ('j1', 1, "
                          "'succeeded', 'old job', '{}', 'cpu', 'cpu', 10, 1.0, 1.0, 5, '', "
                          "'{}', 1, false, '2026-01-01')"))
    engine.dispose()


def _schema_is_current(db):
    with db.engine.connect() as conn:
        assert migrate.current(conn) == migrate.head()
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []


@pytest.mark.parametrize("backend", ["sqlite", "postgresql"])
def test_migrations_from_an_empty_database_and_from_the_previous_schema(backend, tmp_path,
                                                                        request):
    def url(name):
        if backend == "sqlite":
            return f"sqlite:///{tmp_path / name}.db"
        admin = request.getfixturevalue("postgres_admin")
        db = f"sph_migrate_{name}_{os.getpid()}"
        engine = create_engine(admin, isolation_level="AUTOCOMMIT")
        with engine.connect() as conn:
            conn.execute(text(f"DROP DATABASE IF EXISTS {db}"))
            conn.execute(text(f"CREATE DATABASE {db}"))
        engine.dispose()
        return admin.rsplit("/", 1)[0] + "/" + db

    _schema_is_current(Database(url("empty")))
    old = url("old")
    _seed_first_revision(old)
    db = Database(old)
    _schema_is_current(db)
    with db.engine.connect() as conn:
        row = conn.execute(text("SELECT name, changes, storage_bytes, parent_id FROM jobs")).one()
        assert row[0] == "old job" and row[2] == 0 and row[3] is None
        assert conn.execute(text("SELECT is_admin FROM users")).scalar() in (False, 0)
        assert "job_tags" in inspect(conn).get_table_names()
    Database(old)       # a second start finds the schema current and changes nothing
