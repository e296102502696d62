"""Service configuration: one pydantic-settings class, read from ``SPH_*`` environment variables.

The defaults describe the embedded single-machine service of ``sph serve``: everything under one
data folder, SQLite for the job database, and the Celery broker and the live-event streams inside
that same database (no separately installed service). A deployment points ``SPH_DATABASE_URL`` at
PostgreSQL and ``SPH_BROKER_URL`` / ``SPH_REDIS_URL`` at Redis (``docker-compose.yml``).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

STORAGE_URL = re.compile(r"^s3://[a-z0-9][a-z0-9.-]{1,61}[a-z0-9](/.*)?$")


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SPH_", env_file=None, extra="ignore")

    environment: str = Field("development", description="development | production")
    data_dir: Path = Field(Path("sph-data"), description="Root of job folders and embedded DBs.")
    database_url: str | None = Field(None, description="SQLAlchemy URL; default SQLite in "
                                                        "data_dir/jobs.db.")
    broker_url: str | None = Field(None, description="Celery broker; default SQLite in "
                                                      "data_dir/broker.db (kombu SQLAlchemy).")
    redis_url: str | None = Field(None, description="Redis for live-event streams (Redis "
                                                     "Streams); default: a table in the job DB.")
    max_particles: int = Field(5_000_000, gt=0, description="Server-wide particle limit.")
    max_active_jobs_per_user: int = Field(4, gt=0, description="Queued + running per user.")
    max_body_bytes: int = Field(32_000_000, gt=0, description="Largest request body accepted "
                                "(a case with its meshes, base64: a binary STL of 400,000 "
                                "triangles is 20 MB, 27 MB encoded).")
    max_job_seconds: float = Field(24 * 3600, gt=0, description="Run time after which a job is "
                                                                 "stopped (failed, results kept) "
                                                                 "[s].")
    checkpoint_every_s: float = Field(60.0, gt=0, description="Worker checkpoint interval [s].")
    lease_s: float = Field(20.0, gt=0, description="A running job whose worker has not renewed "
                                                   "its lease for this long is re-queued [s].")
    reaper_every_s: float = Field(2.0, gt=0, description="How often the API checks leases [s].")
    requeue_after_s: float = Field(10.0, gt=0, description="A queued job whose broker message "
                                                           "vanished is re-sent after this [s].")
    event_flush_s: float = Field(600.0, gt=0, description="How long a finished job's worker "
                                                          "waits for an unreachable event "
                                                          "stream to take its last events [s].")
    quota_bytes: int = Field(20 * 2**30, gt=0, description="Storage per user (job folders); a "
                                                            "user over it cannot submit [bytes]. "
                                                            "An admin can set one per user.")
    retention_days: float | None = Field(None, gt=0, description="Finished jobs older than this "
                                                                 "are deleted with their files "
                                                                 "[days]; default: kept.")
    max_study_members: int = Field(1000, gt=0, description="Most member jobs one study may "
                                   "have (the sweep's combinations); a larger one is refused.")
    result_backend_url: str | None = Field(None, description="Celery result backend, which "
                                           "only a study's chord uses (its members' "
                                           "completions); default: the Redis of "
                                           "SPH_BROKER_URL when that is Redis, else SQLite in "
                                           "data_dir/results.db.")
    cpu_queue: str = Field("cpu", description="Celery queue of CPU workers.")
    gpu_queue: str = Field("gpu", description="Celery queue of GPU workers.")
    cpu_threads: int | None = Field(None, description="Numba threads for CPU jobs.")
    web_dir: Path | None = Field(None, description="Built web page to serve at /.")
    storage_url: str | None = Field(None, description="Object store of job results, "
                                    "s3://bucket[/prefix] (S3 or MinIO; the bucket is created "
                                    "if missing); default: the job folders in data_dir.")
    s3_endpoint_url: str | None = Field(None, description="The store's address when it is not "
                                        "AWS, e.g. http://minio:9000.")
    s3_access_key: str | None = Field(None, description="Store access key; default: boto3's "
                                      "own chain (AWS_* variables, instance role).")
    s3_secret_key: str | None = Field(None, description="Store secret key.")
    s3_region: str = Field("us-east-1", description="Store region.")

    @field_validator("storage_url")
    @classmethod
    def _storage_url_is_s3(cls, url):
        if url is not None and not STORAGE_URL.match(url):
            raise ValueError(f"SPH_STORAGE_URL must be s3://bucket or s3://bucket/prefix (a "
                             f"bucket name of 3 to 63 lowercase letters, digits, dots and "
                             f"hyphens), not {url!r}")
        return url

    @field_validator("s3_endpoint_url")
    @classmethod
    def _endpoint_is_http(cls, url):
        if url is not None and not url.startswith(("http://", "https://")):
            raise ValueError(f"SPH_S3_ENDPOINT_URL must start with http:// or https://, "
                             f"not {url!r}")
        return url

    @model_validator(mode="after")
    def _production_is_explicit(self):
        if self.environment == "production":
            missing = [n for n in ("database_url", "broker_url", "redis_url")
                       if getattr(self, n) is None]
            if missing:
                raise ValueError("production needs explicit " + ", ".join(
                    "SPH_" + m.upper() for m in missing) + " (no embedded defaults)")
        return self

    @property
    def db_url(self) -> str:
        return self.database_url or f"sqlite:///{(self.data_dir / 'jobs.db').resolve()}"

    @property
    def celery_broker(self) -> str:
        return self.broker_url or \
            f"sphsqlite+sqlite:///{(self.data_dir / 'broker.db').resolve()}"

    @property
    def celery_results(self) -> str:
        if self.result_backend_url:
            return self.result_backend_url
        if self.celery_broker.startswith(("redis://", "rediss://")):
            return self.celery_broker
        return f"db+sqlite:///{(self.data_dir / 'results.db').resolve()}"

    @property
    def jobs_dir(self) -> Path:
        return self.data_dir / "jobs"


@functools.lru_cache(maxsize=1)
def get_settings() -> Settings:
    s = Settings()
    s.data_dir.mkdir(parents=True, exist_ok=True)
    s.jobs_dir.mkdir(parents=True, exist_ok=True)
    return s
