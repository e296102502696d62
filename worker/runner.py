"""Running one job: claim it, run the engine with live callbacks, record the outcome.

The runner is Celery-free so tests can drive it directly; ``worker.tasks`` wraps it in a task.

- *Claim*: an atomic update moves the job from ``queued`` to ``running`` and makes this run its
  attempt ``n`` (``attempts`` + 1) with a lease; a run that cannot claim (already running
  elsewhere, finished, cancelled) does nothing.
- *Fencing*: every later write to the job's row names the attempt (``attempts == n``, status
  ``running``), so it lands only while this run owns the job. A thread renews the lease every
  quarter of ``SPH_LEASE_S``; when a renewal finds the job taken over, or no renewal succeeded
  for a whole lease (the process was stopped, the database unreachable), the run is abandoned
  at its next step: the engine stops without writing its results, no event is published, the
  final status is not written. The run's files are only ever in its own attempt folder
  (``server.storage``), so nothing it wrote before can reach the attempt that took over.
- *Resume*: an attempt starts from the newest checkpoint of the earlier attempts, or of the
  parent job for a continuation (extend, restart); probe samples already in the stream are not
  published again.
- *Object store* (``SPH_STORAGE_URL``): the attempt's frames, case and checkpoints go to the
  store while it runs, and its whole folder before its final status is written, so the API
  never sees a finished job whose files are not there yet; a resume pulls its source from the
  store (it may have run on another machine). The local folder is then scratch, removed when
  the job ends.
- *Events* go through :class:`worker.publisher.EventPublisher`: a stream outage never stops or
  fails the run.
- *Cancel*: the engine asks ``should_stop`` between steps; the runner answers from the database's
  ``cancel_requested`` flag (read at most every 0.5 s), and stops a job that has run longer
  than ``max_job_seconds`` (it ends ``failed``, its partial results kept).
"""

from __future__ import annotations

import datetime as dt
import logging
import os
import shutil
import socket
import threading
import time
import traceback

from sqlalchemy import update

from engine.case import case_from_dict
from engine.run import Abandoned, Callbacks, Simulation
from server import objectstore, storage
from server.db import CANCELLED, FAILED, QUEUED, RUNNING, SUCCEEDED, Database, Job, now
from server.streams import EventStream, probe_counts
from worker.publisher import EventPublisher
from worker.study_member import measure_member

log = logging.getLogger("sph.worker")

OUTCOME = {"completed": SUCCEEDED, "diverged": FAILED, "cancelled": CANCELLED}


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class JobRunner:
    def __init__(self, job_id: str, settings, db: Database, stream: EventStream,
                 on_claimed=None):
        self.job_id, self.settings, self.db, self.stream = job_id, settings, db, stream
        self.name = worker_name()
        self.on_claimed = on_claimed
        self.attempt = 0
        self.events: EventPublisher | None = None
        self._stop = threading.Event()
        self._renewed = time.monotonic()
        self._lost = False
        self._cancel_seen = 0.0
        self._cancelled = False
        self._started = time.monotonic()
        self._timed_out = False
        self.store = objectstore.from_settings(settings)
        self.uploads: objectstore.CheckpointUploads | None = None

    # Database -------------------------------------------------------------------------------
    def _lease(self) -> dt.datetime:
        return now() + dt.timedelta(seconds=self.settings.lease_s)

    def claim(self) -> bool:
        with self.db.session() as s, s.begin():
            job = s.get(Job, self.job_id)
            if job is None:
                return False
            attempt = job.attempts + 1
            res = s.execute(update(Job).where(
                Job.id == self.job_id, Job.status == QUEUED, Job.attempts == job.attempts,
                Job.cancel_requested.is_(False)).values(
                status=RUNNING, attempts=attempt, worker=self.name, lease_until=self._lease(),
                started_at=now()))
        if res.rowcount == 1:
            self.attempt, self._renewed = attempt, time.monotonic()
        return res.rowcount == 1

    def _owned(self, s, **values) -> bool:
        """Update the job's row only while this attempt owns it; False when it does not."""
        res = s.execute(update(Job).where(
            Job.id == self.job_id, Job.attempts == self.attempt, Job.worker == self.name,
            Job.status == RUNNING).values(**values))
        return res.rowcount == 1

    def _renew_lease(self):
        while not self._stop.wait(self.settings.lease_s / 4):
            try:
                with self.db.session() as s, s.begin():
                    owned = self._owned(s, lease_until=self._lease())
            except Exception as exc:   # the database may be away: the lease clock decides
                log.warning("job %s: lease renewal failed (%s)", self.job_id, exc)
                continue
            if not owned:
                self._lose("the job was taken over (lease lapsed or re-queued)")
                return
            self._renewed = time.monotonic()

    def _lose(self, why: str):
        if not self._lost:
            log.error("job %s attempt %d: %s; abandoning the run", self.job_id, self.attempt, why)
        self._lost = True
        if self.events is not None:
            self.events.abandon()

    def _check_lease(self) -> None:
        """Raise Abandoned once the job is lost (taken over, or no renewal for a lease)."""
        t = time.monotonic()
        if t - self._renewed > self.settings.lease_s:
            self._lose(f"no lease renewal for {t - self._renewed:.1f} s")
        if self._lost:
            raise Abandoned(self.job_id)

    def _should_stop(self) -> bool:
        self._check_lease()
        t = time.monotonic()
        if t - self._started > self.settings.max_job_seconds:
            self._timed_out = True
            return True
        if t - self._cancel_seen >= 0.5:
            self._cancel_seen = t
            with self.db.session() as s:
                job = s.get(Job, self.job_id)
                self._cancelled = bool(job is None or job.cancel_requested)
        return self._cancelled

    def _on_progress(self, p):
        with self.db.session() as s, s.begin():
            if not self._owned(s, sim_time=p.time, steps=p.step, eta_s=p.eta_s,
                               n_particles=p.particles):
                self._lose("the job was taken over")
                return
        if self.uploads is not None:
            self.uploads.offer()
        self.events.append("progress", {
            "time": p.time, "t_end": p.t_end, "steps": p.step, "particles": p.particles,
            "excluded": p.n_excluded, "eta_s": p.eta_s})

    # The run --------------------------------------------------------------------------------
    def run(self) -> str | None:
        if not self.claim():
            log.info("job %s not claimable (taken, finished or cancelled)", self.job_id)
            return None
        if self.on_claimed:
            try:
                self.on_claimed(self.job_id)
            except Exception as exc:   # a broker outage must not stop a claimed job
                log.warning("job %s: on_claimed failed (%s)", self.job_id, exc)
        with self.db.session() as s:
            job = s.get(Job, self.job_id)
            parent = s.get(Job, job.parent_id) if job.parent_id else None
        self.events = EventPublisher(self.stream, self.job_id, f"{self.name}/{self.attempt}")
        self.events.append("status", {"status": RUNNING, "attempt": self.attempt,
                                      "worker": self.name})
        renew = threading.Thread(target=self._renew_lease, daemon=True)
        renew.start()
        folder = storage.attempt_folder(self.settings.jobs_dir, self.job_id, self.attempt)
        try:
            status, verdict, message, timings, final = self._attempt(job, parent, folder)
            storage.keep_one_copy(folder)
            if job.study_id is not None:   # measured here, where the files are, with the outcome
                final["metrics"] = measure_member(self.db, job, folder, status == SUCCEEDED)
            self._ship(folder)     # while the lease is still renewed: a large upload takes time
        except Abandoned:
            return self._abandoned()
        finally:
            self._stop.set()
        root = storage.job_root(self.settings.jobs_dir, self.job_id)
        with self.db.session() as s, s.begin():
            owned = not self._lost and self._owned(
                s, status=status, verdict=verdict, message=message, timings=timings,
                finished_at=now(), lease_until=None,
                storage_bytes=storage.folder_bytes(folder), **final)
        if not owned:
            return self._abandoned()
        storage.remove_other_attempts(root, self.attempt)
        if self.store is not None:
            self.store.delete(self.job_id, keep=self.attempt)
            shutil.rmtree(root, ignore_errors=True)
        self.events.append("status", {"status": status, "verdict": verdict, "message": message})
        self.events.close(self.settings.event_flush_s)
        return status

    def _attempt(self, job, parent, folder):
        """Prepare the attempt's folder and run it: (status, verdict, message, timings, the
        final progress). An engine or I/O failure ends the job failed, it does not hang."""
        try:
            storage.prepare_attempt(folder, storage.resume_source(
                self.settings.jobs_dir, self.job_id, self.attempt, parent, self.store))
            if self.store is not None:
                self.uploads = objectstore.CheckpointUploads(self.store, folder, self.job_id,
                                                             self.attempt)
            status, verdict, message, timings = self._simulate(job, folder)
        except Abandoned:
            raise
        except Exception as exc:
            log.error("job %s failed:\n%s", self.job_id, traceback.format_exc())
            return FAILED, "error", f"{type(exc).__name__}: {exc}", {}, {}
        if self._timed_out:
            status, message = FAILED, (
                f"stopped after the server's limit of {self.settings.max_job_seconds:g} s "
                f"of run time (SPH_MAX_JOB_SECONDS); partial results kept; {message}")
        final = {"sim_time": timings.pop("t_reached"), "steps": timings["steps"], "eta_s": 0.0}
        return status, verdict, message, timings, final

    def _ship(self, folder) -> None:
        """The attempt's folder into the store, as it ends; a store outage is waited out for
        as long as the job stays this run's."""
        if self.store is None:
            return
        if self.uploads is not None:
            self.uploads.close()
        delay = 0.5
        while True:
            try:
                self.store.sync_up(folder, self.job_id, self.attempt)
                return
            except Exception as exc:
                log.warning("job %s: object store unreachable (%s); retrying", self.job_id, exc)
                self._check_lease()
                time.sleep(delay)
                delay = min(2 * delay, 30.0)

    def _abandoned(self) -> None:
        """The run lost the job: publish nothing, write nothing; its folder is scratch that
        the owning attempt removes when it ends (or here, if that already happened)."""
        self._lose("abandoned")
        if self.uploads is not None:
            self.uploads.close()
        with self.db.session() as s:
            job = s.get(Job, self.job_id)
        if job is None or (job.attempts > self.attempt and job.status not in (QUEUED, RUNNING)):
            storage.remove_other_attempts(
                storage.job_root(self.settings.jobs_dir, self.job_id),
                job.attempts if job else -1)
            if self.store is not None:
                self.store.delete(self.job_id, keep=job.attempts if job else None)
        return None

    def _published_counts(self) -> dict[str, int]:
        """Samples the stream already has per probe, waiting out a stream outage."""
        delay = 0.2
        while True:
            try:
                return probe_counts(self.stream, self.job_id)
            except Exception as exc:   # the stream is away: the lease keeps the job ours
                log.warning("job %s: event stream unreachable (%s); retrying", self.job_id, exc)
                if self._lost:
                    raise Abandoned(self.job_id) from None
                time.sleep(delay)
                delay = min(2 * delay, 5.0)

    def _simulate(self, job, folder):
        published = self._published_counts()

        def on_probe(name, index, t, value):
            if index >= published.get(name, 0):
                self.events.append("probe", {"probe": name, "index": index, "t": t,
                                             "value": value})

        def on_frame(index, t):
            self.events.append("frame", {"index": index, "t": t})

        cb = Callbacks(on_progress=self._on_progress, on_probe=on_probe, on_frame=on_frame,
                       should_stop=self._should_stop, progress_every_s=0.5)
        kwargs = dict(threads=self.settings.cpu_threads,
                      checkpoint_every=self.settings.checkpoint_every_s,
                      max_particles=self.settings.max_particles, callbacks=cb)
        if storage.has_checkpoint(folder):
            sim = Simulation.resume(folder, job.backend, **kwargs)
        else:   # VTK is built from result.h5 on request: one copy of the frames
            case = case_from_dict({**job.case, "output": {**job.case["output"], "vtk": False}})
            sim = Simulation(case, folder, job.backend, **kwargs)
        report = sim.run(t_end=job.t_end)
        timings = {"wall_time_s": report.wall_time_s, "setup_time_s": report.setup_time_s,
                   "compile_time_s": report.compile_time_s, "run_time_s": report.run_time_s,
                   "particle_steps_per_s": report.particle_steps_per_s,
                   "steps": report.steps, "backend": report.backend, "device": report.device,
                   "kernel_variant": report.kernel_variant, "n_excluded": report.n_excluded,
                   "resumed_from_step": report.resumed_from_step,
                   "t_reached": report.t_reached}
        return OUTCOME[report.verdict], report.verdict, report.message, timings
