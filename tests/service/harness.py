"""Process harness: a private redis-server, PostgreSQL cluster and S3 server (moto), the API
under uvicorn, Celery workers.

Used by the service tests' fixtures (``conftest.py``) and by ``bench/service_latency.py``.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate, timeout=60.0, every=0.1, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


class RedisServer:
    """A private redis-server on a free port that keeps nothing on disk (restartable)."""

    def __init__(self, folder: Path):
        self.folder, self.port, self.proc = folder, free_port(), None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self):
        exe = shutil.which("redis-server")
        if exe is None:
            raise RuntimeError("redis-server is not installed (scripts/system_deps.sh installs it)")
        self.proc = subprocess.Popen(
            [exe, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
             "--appendonly", "no", "--dir", str(self.folder)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

        def up():
            try:
                with socket.create_connection(("127.0.0.1", self.port), 0.2):
                    return True
            except OSError:
                return False
        wait_until(up, 20, what="redis-server")

    def stop(self):
        """SIGKILL: the abrupt way Redis goes away."""
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None

    def shutdown(self):
        """``SHUTDOWN NOSAVE``: the orderly way (clients see their connections closed)."""
        with socket.create_connection(("127.0.0.1", self.port), 2) as s:
            s.sendall(b"SHUTDOWN NOSAVE\r\n")
        self.proc.wait(20)
        self.proc = None


class MotoServer:
    """moto's standalone S3 server on a free port, in memory (each start is an empty store)."""

    def __init__(self, folder: Path):
        self.folder, self.port, self.proc = folder, free_port(), None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "moto.server", "-p", str(self.port), "-H", "127.0.0.1"],
            stdout=open(self.folder / "moto.log", "ab"), stderr=subprocess.STDOUT)

        def up():
            if self.proc.poll() is not None:
                raise RuntimeError(f"moto.server exited with {self.proc.returncode}")
            try:
                return httpx.get(self.url + "/moto-api/", timeout=1).status_code == 200
            except httpx.HTTPError:
                return False
        wait_until(up, 30, what="moto.server")

    def stop(self):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            self.proc = None


class PostgresCluster:
    """A private PostgreSQL cluster in a temporary folder on a free port, trust auth on
    127.0.0.1 only: the tests need no access to (or configuration of) a system cluster. As
    root, the server runs as the ``postgres`` user, which Debian's package creates."""

    def __init__(self):
        # Not under pytest's folder: that is root's alone, and the server runs as postgres.
        self.folder = Path(tempfile.mkdtemp(prefix="sph-pg-"))
        self.port, self.proc = free_port(), None
        self.user = "postgres" if os.geteuid() == 0 else None

    @property
    def admin_url(self) -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def _run(self, args, **kw):
        if self.user:
            args = ["runuser", "-u", self.user, "--"] + args
        return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, **kw)

    def start(self):
        bins = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"))
        initdb = shutil.which("initdb") or (str(bins[-1]) if bins else None)
        if initdb is None:
            raise RuntimeError("PostgreSQL's initdb is not installed (scripts/system_deps.sh "
                               "installs postgresql)")
        data = self.folder / "pgdata"
        if self.user:
            shutil.chown(self.folder, self.user)
        if self._run([initdb, "-D", str(data), "-U", "postgres", "--auth=trust",
                      "--no-sync"]).wait() != 0:
            raise RuntimeError(f"initdb failed in {data}")
        postgres = str(Path(initdb).with_name("postgres"))
        self.proc = self._run([postgres, "-D", str(data), "-p", str(self.port), "-h",
                               "127.0.0.1", "-k", str(self.folder), "-c", "fsync=off"])

        def up():
            if self.proc.poll() is not None:
                raise RuntimeError(f"postgres exited with {self.proc.returncode}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), 0.2):
                    return True
            except OSError:
                return False
        wait_until(up, 60, what="PostgreSQL")

    def stop(self):
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            self.proc = None
        shutil.rmtree(self.folder, ignore_errors=True)


@dataclass
class Service:
    """The API in a uvicorn process and any number of worker processes, sharing one config."""
    env: dict
    folder: Path
    port: int = field(default_factory=free_port)
    api: subprocess.Popen | None = None
    workers: list = field(default_factory=list)
    token: str = ""

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _log(self, name):
        return open(self.folder / f"{name}.log", "ab")

    def start_api(self):
        cmd = [sys.executable, "-m", "uvicorn", "server.app:create_app", "--factory",
               "--host", "127.0.0.1", "--port", str(self.port), "--log-level", "warning"]
        self.api = subprocess.Popen(cmd, cwd=ROOT, env=self.env, stdout=self._log("api"),
                                    stderr=subprocess.STDOUT)

        def healthy():
            try:
                return httpx.get(self.url + "/api/v1/healthz", timeout=2).status_code < 600
            except httpx.HTTPError:
                return False
        wait_until(healthy, 60, what="the API")

    def start_worker(self, queues="cpu", env: dict | None = None) -> subprocess.Popen:
        """A worker process; ``env`` adds or overrides variables (its own ``SPH_DATA_DIR``
        makes it a worker on another machine, sharing no disk)."""
        n = len(self.workers)
        cmd = [sys.executable, "-m", "celery", "-A", "worker.app", "worker", "-Q", queues,
               "--pool", "solo", "-n", f"w{n}@%h", "--loglevel", "INFO",
               "--without-gossip", "--without-mingle", "--without-heartbeat"]
        p = subprocess.Popen(cmd, cwd=ROOT, env={**self.env, **(env or {})},
                             stdout=self._log(f"worker{n}"), stderr=subprocess.STDOUT)
        self.workers.append(p)
        return p

    def kill_worker(self, p: subprocess.Popen, sig=signal.SIGKILL):
        p.send_signal(sig)
        p.wait(30)

    def client(self, token=None) -> httpx.Client:
        return httpx.Client(base_url=self.url + "/api/v1", timeout=30, headers={
            "Authorization": f"Bearer {token or self.token}"})

    def stop(self):
        for p in self.workers + ([self.api] if self.api else []):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in self.workers + ([self.api] if self.api else []):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()


def make_service(folder: Path, redis_url: str | None, database_url: str | None = None,
                 **extra) -> Service:
    data = folder / "data"
    data.mkdir(parents=True, exist_ok=True)
    database_url = database_url or f"sqlite:///{(data / 'jobs.db').resolve()}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("SPH_")}
    env.update({"SPH_DATA_DIR": str(data), "SPH_DATABASE_URL": database_url,
                "SPH_LEASE_S": "3", "SPH_REAPER_EVERY_S": "0.5", "SPH_REQUEUE_AFTER_S": "2",
                "SPH_CHECKPOINT_EVERY_S": "1", "SPH_CPU_THREADS": "1",
                "PYTHONPATH": str(ROOT), **{k: str(v) for k, v in extra.items()}})
    if redis_url:
        env.update({"SPH_BROKER_URL": redis_url, "SPH_REDIS_URL": redis_url})
    svc = Service(env, folder)
    from server.auth import create_token
    from server.db import Database
    db = Database(database_url)
    svc.token = create_token(db, "alice")
    return svc
