"""The object store of job files (S3 or MinIO, ``SPH_STORAGE_URL``): moving them between a local
folder and the store, so workers and the API need no shared disk.

Layout: ``<prefix>/jobs/<job id>/attempt-<n>/<path>`` holds the files of the attempt's folder
(``server.storage``) under the same relative paths. A checkpoint's ``host.json`` is removed from
the store before the rest of its checkpoint is replaced and written after it, so whenever the
store has a ``host.json``, the state and the frames it describes are there too: the store
answers "has a checkpoint" exactly as a folder does.

- Workers upload while a job runs (:class:`CheckpointUploads`: frames, the case and each new
  checkpoint, in the background) and mirror the whole attempt folder at its end (:meth:`sync_up`);
  an attempt on another machine pulls what it resumes from (:meth:`ObjectStore.pull_resume`).
- The API lists and streams the files from the store, and reads everything else (frames,
  probes, the VTK zip, checkpoints) through :class:`ReadCache`, a local copy of the attempt, so
  the folder-based code of ``server.storage`` runs unchanged.

The bucket is created when it does not exist (convenient with MinIO and moto; on AWS, where a
bucket is usually made beforehand, that needs the ``s3:CreateBucket`` permission only then).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import boto3
from botocore.config import Config
from botocore.exceptions import ClientError

from engine.io_hdf5 import frame_file
from server import storage

log = logging.getLogger("sph.store")

HOST_JSON = storage.CHECKPOINT.as_posix()
CHUNK = 1 << 20          # streamed downloads are read in 1 MiB pieces


def from_settings(settings) -> ObjectStore | None:
    """The store ``SPH_STORAGE_URL`` names, or None (job files stay in ``data_dir``)."""
    if settings.storage_url is None:
        return None
    return ObjectStore(settings.storage_url, settings.s3_endpoint_url, settings.s3_access_key,
                       settings.s3_secret_key, settings.s3_region)


def _missing(exc: ClientError) -> bool:
    return exc.response["Error"]["Code"] in ("404", "NoSuchKey")


def _files(folder: Path) -> list[str]:
    """Paths of the files under ``folder``, relative to it, with ``/``."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


class ObjectStore:
    """One bucket (and key prefix) of job files. Its methods may be called from several
    threads at once (boto3's clients allow it)."""

    def __init__(self, url: str, endpoint_url: str | None = None, access_key: str | None = None,
                 secret_key: str | None = None, region: str = "us-east-1"):
        parts = urlsplit(url)
        self.bucket, self.prefix, self.region = parts.netloc, parts.path.strip("/"), region
        # MinIO and moto serve buckets under the path, not as host names.
        config = Config(s3={"addressing_style": "path"} if endpoint_url else {},
                        retries={"mode": "standard", "max_attempts": 3},
                        connect_timeout=5, read_timeout=60)
        self.s3 = boto3.client("s3", endpoint_url=endpoint_url, aws_access_key_id=access_key,
                               aws_secret_access_key=secret_key, region_name=region,
                               config=config)
        self._bucket_ready = False

    # Keys -----------------------------------------------------------------------------------
    def _job_key(self, job_id: str) -> str:
        return "/".join(p for p in (self.prefix, "jobs", job_id) if p) + "/"

    def _key(self, job_id: str, attempt: int, rel: str = "") -> str:
        return f"{self._job_key(job_id)}attempt-{attempt}/{rel}"

    def _client(self):
        """The S3 client, once the bucket exists (made on first use if missing)."""
        if not self._bucket_ready:
            try:
                self.s3.head_bucket(Bucket=self.bucket)
            except ClientError as exc:
                if exc.response["Error"]["Code"] not in ("404", "NoSuchBucket"):
                    raise
                extra = {} if self.region == "us-east-1" else {
                    "CreateBucketConfiguration": {"LocationConstraint": self.region}}
                try:
                    self.s3.create_bucket(Bucket=self.bucket, **extra)
                except ClientError as again:   # another process made it first
                    if again.response["Error"]["Code"] not in ("BucketAlreadyOwnedByYou",
                                                                "BucketAlreadyExists"):
                        raise
            self._bucket_ready = True
        return self.s3

    def _objects(self, prefix: str):
        pages = self._client().get_paginator("list_objects_v2").paginate(
            Bucket=self.bucket, Prefix=prefix)
        for page in pages:
            yield from page.get("Contents", [])

    # Listing --------------------------------------------------------------------------------
    def listing(self, job_id: str, attempt: int) -> dict[str, tuple[int, str]]:
        """``{path: (size, etag)}`` of the attempt's files."""
        start = self._key(job_id, attempt)
        return {o["Key"][len(start):]: (o["Size"], o["ETag"]) for o in self._objects(start)}

    def sizes(self, job_id: str, attempt: int) -> dict[str, int]:
        return {k: size for k, (size, _) in self.listing(job_id, attempt).items()}

    def attempts(self, job_id: str) -> list[int]:
        """Attempt numbers with files in the store, newest first."""
        pages = self._client().get_paginator("list_objects_v2").paginate(
            Bucket=self.bucket, Prefix=self._job_key(job_id), Delimiter="/")
        found = (storage.ATTEMPT.match(p["Prefix"].rstrip("/").rsplit("/", 1)[-1])
                 for page in pages for p in page.get("CommonPrefixes", []))
        return sorted((int(m.group(1)) for m in found if m), reverse=True)

    def has_checkpoint(self, job_id: str, attempt: int) -> bool:
        try:
            self._client().head_object(Bucket=self.bucket,
                                       Key=self._key(job_id, attempt, HOST_JSON))
        except ClientError as exc:
            if _missing(exc):
                return False
            raise
        return True

    # Up -------------------------------------------------------------------------------------
    def upload(self, folder: Path, job_id: str, attempt: int,
               names: list[str] | None = None) -> None:
        """Upload the files of ``folder`` (or only ``names``, paths relative to it) as the
        attempt's; a checkpoint's ``host.json`` goes last (see the module's docstring)."""
        names = _files(folder) if names is None else sorted(names)
        s3 = self._client()
        if any(n.startswith("checkpoint/") for n in names):
            s3.delete_object(Bucket=self.bucket, Key=self._key(job_id, attempt, HOST_JSON))
        for rel in sorted(names, key=lambda n: n == HOST_JSON):
            s3.upload_file(str(folder / rel), self.bucket, self._key(job_id, attempt, rel))

    def sync_up(self, folder: Path, job_id: str, attempt: int) -> None:
        """Make the attempt's objects what ``folder`` holds: everything uploaded, and the
        objects of files the folder no longer has (frames now in result.h5) removed."""
        present = _files(folder)
        self.upload(folder, job_id, attempt, present)
        gone = set(self.listing(job_id, attempt)) - set(present)
        self._delete([self._key(job_id, attempt, rel) for rel in sorted(gone)])

    # Down -----------------------------------------------------------------------------------
    def _download(self, key: str, path: Path) -> None:
        """Into a temporary file then renamed, so a reader never sees half a file and one
        holding the old file keeps it."""
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        os.close(fd)
        try:
            self._client().download_file(self.bucket, key, tmp)
            os.replace(tmp, path)
        finally:
            Path(tmp).unlink(missing_ok=True)

    def download(self, job_id: str, attempt: int, folder: Path, names: list[str]) -> None:
        for rel in names:
            self._download(self._key(job_id, attempt, rel), folder / rel)

    def pull_resume(self, job_id: str, attempt: int, folder: Path) -> None:
        """Replace ``folder`` with what an attempt resuming from this one needs
        (``storage.prepare_attempt``): the checkpoint, the case and the frames before the
        checkpoint, and ``result.h5`` when some of those frames are only in it."""
        listing = self.listing(job_id, attempt)
        shutil.rmtree(folder, ignore_errors=True)
        self.download(job_id, attempt, folder, [
            n for n in listing if n.startswith("checkpoint/") or n == "case.json"])
        count = json.loads((folder / storage.CHECKPOINT).read_text())["frame_index"]
        frames = [frame_file(Path(), k).as_posix() for k in range(count)]
        present = [f for f in frames if f in listing]
        self.download(job_id, attempt, folder, present +
                      (["result.h5"] if len(present) < len(frames) else []))

    def mirror(self, job_id: str, attempt: int, folder: Path,
               held: dict[str, str]) -> dict[str, str]:
        """Make ``folder`` a copy of the attempt's objects. ``held`` is ``{path: etag}`` of
        what the folder has: only objects that changed are downloaded, files the store no
        longer has are removed. Returns the new ``{path: etag}``."""
        listing = self.listing(job_id, attempt)
        for rel in set(held) - set(listing):
            (folder / rel).unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        out = {}
        for rel, (_, etag) in listing.items():
            if held.get(rel) != etag or not (folder / rel).is_file():
                try:
                    self._download(self._key(job_id, attempt, rel), folder / rel)
                except ClientError as exc:
                    if not _missing(exc):
                        raise
                    continue    # removed since the listing (frames once result.h5 is in)
            out[rel] = etag
        return out

    def stream(self, job_id: str, attempt: int, name: str) -> tuple[Iterator[bytes], int]:
        """The object's bytes as an iterator of ``CHUNK`` pieces (never all in memory) and
        its size. Opened here, so a missing object raises FileNotFoundError before a response
        starts."""
        try:
            obj = self._client().get_object(Bucket=self.bucket,
                                            Key=self._key(job_id, attempt, name))
        except ClientError as exc:
            if _missing(exc):
                raise FileNotFoundError(name) from None
            raise

        def chunks():
            try:
                yield from obj["Body"].iter_chunks(CHUNK)
            finally:
                obj["Body"].close()
        return chunks(), obj["ContentLength"]

    # Removal --------------------------------------------------------------------------------
    def _delete(self, keys: list[str]) -> None:
        for i in range(0, len(keys), 1000):     # DeleteObjects takes at most 1000 keys
            self._client().delete_objects(Bucket=self.bucket, Delete={
                "Objects": [{"Key": k} for k in keys[i:i + 1000]], "Quiet": True})

    def delete(self, job_id: str, keep: int | None = None) -> None:
        """Remove the job's objects, all of them or all but attempt ``keep``'s."""
        kept = None if keep is None else self._key(job_id, keep)
        self._delete([o["Key"] for o in self._objects(self._job_key(job_id))
                      if kept is None or not o["Key"].startswith(kept)])


class CheckpointUploads:
    """The store's copy of a running attempt, kept up by a background thread so the run never
    waits on the network.

    :meth:`offer` runs on the engine's thread between steps (from the progress callback), when
    no file is half written: what is new in the folder (the case, each frame, a new checkpoint)
    is hard-linked into a snapshot folder beside it (the engine replaces files, it never rewrites
    them, so a link keeps what it had) and queued. The thread uploads snapshots in order, so the
    frames a checkpoint counts are in the store before its ``host.json``; only the newest queued
    checkpoint is kept; a failed upload is retried, the run goes on meanwhile.
    """

    def __init__(self, store: ObjectStore, folder: Path, job_id: str, attempt: int):
        self.store, self.folder, self.job_id, self.attempt = store, folder, job_id, attempt
        self._seen: dict[str, tuple[int, int]] = {}     # path -> (inode, mtime) queued
        self._queue: list[Path] = []
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name=f"upload-{job_id}")
        self._thread.start()

    def _new_files(self) -> list[str]:
        out = []
        candidates = [self.folder / "case.json", *(self.folder / "frames").glob("frame_*.h5"),
                      *(self.folder / "checkpoint").glob("*")]
        for p in candidates:
            try:
                st = p.stat()
            except FileNotFoundError:
                continue
            rel = p.relative_to(self.folder).as_posix()
            if self._seen.get(rel) != (st.st_ino, st.st_mtime_ns):
                self._seen[rel] = (st.st_ino, st.st_mtime_ns)
                out.append(rel)
        return out

    def offer(self) -> None:
        new = self._new_files()
        if not new:
            return
        snap = Path(tempfile.mkdtemp(prefix=f".upload-{self.folder.name}-",
                                     dir=self.folder.parent))
        for rel in new:
            storage.link(self.folder / rel, snap / rel)
        with self._cv:
            if HOST_JSON in new:   # a newer checkpoint: the queued ones need not go (the one
                # being uploaded is not in the queue)
                for old in self._queue:
                    shutil.rmtree(old / "checkpoint", ignore_errors=True)
            self._queue.append(snap)
            self._cv.notify()

    def _run(self) -> None:
        delay = 0.5
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._queue or self._closed)
                if self._closed:
                    return
                snap = self._queue.pop(0)
            try:
                self.store.upload(snap, self.job_id, self.attempt)
            except Exception as exc:   # the store is away: retried, the run goes on
                log.warning("job %s: upload to the object store failed (%s); retrying",
                            self.job_id, exc)
                with self._cv:
                    if any((s / "checkpoint").is_dir() for s in self._queue):
                        shutil.rmtree(snap / "checkpoint", ignore_errors=True)
                    self._queue.insert(0, snap)
                    self._cv.wait_for(lambda: self._closed, delay)
                delay = min(2 * delay, 30.0)
                continue
            delay = 0.5
            shutil.rmtree(snap, ignore_errors=True)

    def close(self) -> None:
        """Stop: wait for the upload under way (so it cannot land after the attempt's final
        :meth:`ObjectStore.sync_up`), drop the queued ones (that sync covers them)."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._thread.join()
        for snap in self._queue:
            shutil.rmtree(snap, ignore_errors=True)
        self._queue.clear()


class ReadCache:
    """The API host's read-through copy of job attempts: ``data_dir/cache/jobs/<id>/
    attempt-<n>`` mirrors the store's objects of the job's current attempt, synced again when
    the job's row changed (status, attempt, steps), so the folder-based readers of
    ``server.storage`` work as on a shared disk. One job's syncs run one at a time."""

    def __init__(self, store: ObjectStore, root: Path):
        self.store, self.root = store, Path(root)
        self._locks: dict[str, threading.Lock] = {}
        self._guard = threading.Lock()

    def _lock(self, job_id: str) -> threading.Lock:
        with self._guard:
            return self._locks.setdefault(job_id, threading.Lock())

    def folder(self, job) -> Path:
        folder = storage.current_folder(self.root, job)
        stamp = f"{job.status}/{job.attempts}/{job.steps}/{job.finished_at}"
        marker = storage.job_root(self.root, job.id) / "synced.json"
        with self._lock(job.id):
            state = json.loads(marker.read_text()) if marker.is_file() else {}
            if state.get("stamp") == stamp:
                return folder
            held = state.get("held", {}) if state.get("attempt") == job.attempts else {}
            held = self.store.mirror(job.id, job.attempts, folder, held)
            storage.remove_other_attempts(folder.parent, job.attempts)
            tmp = marker.with_suffix(".tmp")     # a crash never leaves half a marker
            tmp.write_text(json.dumps({"stamp": stamp, "attempt": job.attempts, "held": held}))
            os.replace(tmp, marker)
        return folder

    def drop(self, job_id: str) -> None:
        with self._lock(job_id):
            shutil.rmtree(storage.job_root(self.root, job_id), ignore_errors=True)
