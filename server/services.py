"""The services one process of the deployment uses: job database, event stream, broker and
the job and study services over them. The API builds them at start-up, each worker once."""

from __future__ import annotations

from dataclasses import dataclass

from server.broker import Broker
from server.db import Database
from server.jobs import JobService
from server.settings import Settings
from server.studies import StudyService
from server.streams import make_stream


@dataclass
class Services:
    settings: Settings
    db: Database
    stream: object
    broker: Broker
    jobs: JobService
    studies: StudyService


def build_services(settings: Settings, celery_app=None) -> Services:
    """The services of ``settings``, the broker on ``celery_app`` if given."""
    db = Database(settings.db_url)
    stream = make_stream(settings, db)
    broker = Broker(settings, celery_app)
    jobs = JobService(settings, db, stream, broker)
    return Services(settings, db, stream, broker, jobs,
                    StudyService(settings, db, jobs, broker))
