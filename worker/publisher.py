"""A job's live events from the worker's side: buffered, retried, published exactly once.

The engine must never wait for, or fail because of, the event stream: ``append`` only queues the
event, and a thread publishes the queue in order, in batches that land whole or not at all
(``append_many``). When the stream is unreachable (Redis restarted, shut down or killed) the
thread retries with exponential backoff, however long the outage lasts, while the run goes on.

Exactly once: every event carries ``<publisher>:<sequence>``. After an outage the thread asks
the stream for the highest sequence of this publisher it holds, and publishes everything after
it again from its history: a batch whose reply was lost is not repeated, and events a restarted
Redis lost (or a whole lost stream) are restored. The history keeps every event except
superseded progress events (only the latest progress matters to a reader).
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict

log = logging.getLogger("sph.worker")

BATCH = 200
BACKOFF_S = (0.2, 2.0)     # first retry delay, longest delay (a retry costs a refused connect)


class EventPublisher:
    def __init__(self, stream, job_id: str, publisher: str):
        self.stream, self.job_id, self.publisher = stream, job_id, publisher
        self._history: OrderedDict[int, tuple[str, dict]] = OrderedDict()
        self._sent = 0                  # highest sequence known to be in the stream
        self._seq = 0
        self._last_progress = None
        self._cond = threading.Condition()
        self._closing = self._abandoned = False
        self.outages = 0
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name=f"events-{job_id[:8]}")
        self._thread.start()

    def append(self, kind: str, data: dict) -> None:
        with self._cond:
            if self._abandoned:
                return
            self._seq += 1
            self._history[self._seq] = (kind, data)
            if kind == "progress":
                if self._last_progress is not None:
                    del self._history[self._last_progress]
                self._last_progress = self._seq
            self._cond.notify()

    def abandon(self) -> None:
        """Publish nothing more (the run lost its lease: its events are not the job's)."""
        with self._cond:
            self._abandoned = True
            self._cond.notify()

    def close(self, timeout: float) -> bool:
        """Wait until everything is published (at most ``timeout`` s); True when it was."""
        with self._cond:
            self._closing = True
            self._cond.notify()
        self._thread.join(timeout)
        done = not self._thread.is_alive()
        if not done:
            log.error("job %s: %d events not published after %.0f s", self.job_id,
                      self._seq - self._sent, timeout)
            self.abandon()
        return done

    def _pending(self) -> list[tuple[int, str, dict]]:
        return [(seq, *ev) for seq, ev in self._history.items() if seq > self._sent][:BATCH]

    def _run(self):
        delay = None        # None: the stream is up
        while True:
            with self._cond:
                while not self._abandoned and self._sent >= self._seq and not self._closing:
                    self._cond.wait()
                if self._abandoned or (self._closing and self._sent >= self._seq):
                    return
                batch = self._pending()
            try:
                if delay is not None:       # back after an outage: what is in the stream?
                    self._sent = self.stream.last_sequence(self.job_id, self.publisher)
                    with self._cond:
                        batch = self._pending()
                    log.warning("job %s: event stream back; publishing %d events", self.job_id,
                                self._seq - self._sent)
                    delay = None
                if batch:
                    self.stream.append_many(self.job_id, [
                        (kind, data, f"{self.publisher}:{seq}") for seq, kind, data in batch])
                    self._sent = batch[-1][0]
            except Exception as exc:   # any stream failure is an outage to ride out
                if delay is None:
                    self.outages += 1
                    log.warning("job %s: event stream unreachable (%s: %s); buffering",
                                self.job_id, type(exc).__name__, exc)
                delay = BACKOFF_S[0] if delay is None else min(2 * delay, BACKOFF_S[1])
                with self._cond:
                    self._cond.wait_for(lambda: self._abandoned, timeout=delay)
