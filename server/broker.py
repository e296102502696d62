"""Sending jobs to the Celery workers, and what the API asks the broker about.

The broker only carries work; the database says what each job is. A job sent to a Redis broker
also leaves a marker key there: a queued job whose marker is gone (Redis restarted and lost its
queue) is sent again by the reaper. The embedded SQLite broker keeps its messages on disk.
"""

from __future__ import annotations

from celery import Celery

from worker.app import FINISH_TASK, MEMBER_TASK, TASK_NAME, make_celery


class Broker:
    def __init__(self, settings, app: Celery | None = None):
        self.settings = settings
        self.app = app or make_celery(settings)
        url = settings.celery_broker
        self._redis = None
        if url.startswith(("redis://", "rediss://")):
            import redis
            self._redis = redis.Redis.from_url(url, socket_timeout=5, socket_connect_timeout=5)

    @staticmethod
    def _marker(job_id: str) -> str:
        return f"sph:enqueued:{job_id}"

    def _mark_sent(self, job_id: str, queue: str) -> None:
        if self._redis is not None:
            self._redis.set(self._marker(job_id), queue)

    def send(self, job_id: str, queue: str) -> None:
        self._mark_sent(job_id, queue)
        self.app.send_task(TASK_NAME, args=[job_id], queue=queue)

    def send_study(self, study_id: str, members: list[tuple[str, str]]) -> None:
        """A study's ``(job_id, queue)`` members as one chord: a group any number of workers
        take from, and the study's callback once the last member task has returned."""
        from celery import chord
        for job_id, queue in members:
            self._mark_sent(job_id, queue)
        header = [self.app.signature(MEMBER_TASK, args=[job_id], queue=queue)
                  for job_id, queue in members]
        chord(header)(self.app.signature(FINISH_TASK, args=[study_id],
                                         queue=self.settings.cpu_queue))

    def message_lost(self, job_id: str) -> bool:
        """True when a Redis broker no longer knows the job was sent (it restarted)."""
        if self._redis is None:
            return False
        return not self._redis.exists(self._marker(job_id))

    def clear(self, job_id: str) -> None:
        if self._redis is not None:
            self._redis.delete(self._marker(job_id))

    def ping(self) -> bool:
        with self.app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=3)
        return True

    def queue_length(self, queue: str) -> int:
        with self.app.connection_for_write() as conn:
            channel = conn.default_channel
            size = getattr(channel, "_size", None)
            return int(size(queue)) if size else 0
