"""Fixtures that start real processes: redis-server, PostgreSQL databases, an S3 server, the
API, workers."""

from __future__ import annotations

import os

import pytest
from fastapi.testclient import TestClient

from tests.service.harness import MotoServer, PostgresCluster, RedisServer, make_service


@pytest.fixture
def api(tmp_path):
    """The app in-process (no worker, no reaper) with users alice and bob and an admin."""
    from server.app import create_app
    from server.auth import create_token
    from server.settings import Settings
    settings = Settings(data_dir=tmp_path / "data", max_active_jobs_per_user=2,
                        max_particles=200_000, max_body_bytes=200_000)
    settings.jobs_dir.mkdir(parents=True)
    app = create_app(settings, reaper=False)
    db = app.state.services.db
    tokens = {n: create_token(db, n, admin=n == "root") for n in ("alice", "bob", "root")}
    with TestClient(app, raise_server_exceptions=False) as client:
        for name, token in tokens.items():
            setattr(client, name, {"Authorization": f"Bearer {token}"})
        client.services = app.state.services
        yield client


@pytest.fixture
def redis_server(tmp_path):
    r = RedisServer(tmp_path)
    r.start()
    yield r
    r.stop()


@pytest.fixture
def s3_server(tmp_path):
    """An empty S3-compatible store (moto's server); its ``url`` is the endpoint."""
    m = MotoServer(tmp_path)
    m.start()
    yield m
    m.stop()


@pytest.fixture
def redis_service(tmp_path, redis_server):
    svc = make_service(tmp_path, redis_server.url)
    svc.start_api()
    yield svc
    svc.stop()


@pytest.fixture(scope="session")
def postgres_admin():
    """The admin URL of a PostgreSQL server: ``SPH_TEST_POSTGRES`` if set, else a private
    cluster started for this test session in a temporary folder."""
    if os.environ.get("SPH_TEST_POSTGRES"):
        yield os.environ["SPH_TEST_POSTGRES"]
        return
    cluster = PostgresCluster()
    cluster.start()
    yield cluster.admin_url
    cluster.stop()


@pytest.fixture
def postgres_url(postgres_admin):
    """A fresh database on that server (as in the compose deployment)."""
    import uuid

    from sqlalchemy import create_engine, text
    admin = create_engine(postgres_admin, isolation_level="AUTOCOMMIT")
    name = f"sph_test_{uuid.uuid4().hex[:12]}"
    try:
        with admin.connect() as c:
            c.execute(text(f"CREATE DATABASE {name}"))
    except Exception as exc:
        pytest.fail(f"PostgreSQL at {postgres_admin} is not reachable ({exc})")
    yield postgres_admin.rsplit("/", 1)[0] + "/" + name
    with admin.connect() as c:
        c.execute(text(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)"))
    admin.dispose()


@pytest.fixture
def deployed_service(tmp_path, redis_server, postgres_url):
    """The compose deployment's processes, natively: Redis broker and streams, PostgreSQL."""
    svc = make_service(tmp_path, redis_server.url, postgres_url)
    svc.start_api()
    yield svc
    svc.stop()


@pytest.fixture
def embedded_service(tmp_path):
    svc = make_service(tmp_path, None)
    svc.start_api()
    yield svc
    svc.stop()
