"""Job folders: one folder per attempt, one copy of the frames, usage, quotas and retention.

Layout: ``jobs/<id>/attempt-<n>/`` is the engine's output folder of the job's n-th attempt
(``job.attempts`` names the current one). A worker runs only in the folder of the attempt it
claimed, so a worker that lost its lease can never overwrite the files of the attempt that took
over. A new attempt, or a continuation (extend, restart), starts from the newest checkpoint of
the previous attempts (or of the parent job): the checkpoint, the case and the frames written
before it are hard-linked into the new folder (the engine replaces files, never rewrites them,
so a link is never changed under another attempt), or extracted from the source's
``result.h5`` when its frame files are gone.

With an object store (``server.objectstore``) the layout is the same in the store: a worker's
folders are scratch and the API reads a synced copy.

One copy of the frames: while a job runs they are ``frames/frame_*.h5``; when it ends they are
in ``result.h5`` and the frame files are removed. The VTK collection (``vtk.zip``) is built from
``result.h5`` on request. The checkpoint stays, so a finished job can be extended or restarted.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

import h5py

from engine.io_hdf5 import frame_file, frame_name, write_frame_file
from engine.io_vtk import export_vtk

ATTEMPT = re.compile(r"^attempt-(\d+)$")
CHECKPOINT = Path("checkpoint") / "host.json"


def job_root(jobs_dir: Path, job_id: str) -> Path:
    return Path(jobs_dir) / job_id


def attempt_folder(jobs_dir: Path, job_id: str, attempt: int) -> Path:
    return job_root(jobs_dir, job_id) / f"attempt-{attempt}"


def current_folder(jobs_dir: Path, job) -> Path:
    """The folder whose files the API serves: the job's current attempt."""
    return attempt_folder(jobs_dir, job.id, job.attempts)


def attempts(root: Path) -> list[int]:
    """Attempt numbers with a folder under ``root``, newest first."""
    if not root.is_dir():
        return []
    found = (ATTEMPT.match(p.name) for p in root.iterdir())
    return sorted((int(m.group(1)) for m in found if m), reverse=True)


def has_checkpoint(folder: Path) -> bool:
    return (folder / CHECKPOINT).is_file()


def resume_source(jobs_dir: Path, job_id: str, attempt: int, parent=None,
                  store=None) -> Path | None:
    """The folder the ``attempt`` starts from: the newest earlier attempt with a checkpoint,
    else the ``parent`` job's current attempt (a continuation), else none (a fresh run).

    With an object store (``server.objectstore``) the store says which attempts have a
    checkpoint, and the source's files are pulled into its folder first: the attempt that
    wrote them may have run on another machine."""
    candidates = [(job_id, n) for n in (store.attempts(job_id) if store else
                                        attempts(job_root(jobs_dir, job_id))) if n < attempt]
    if parent is not None:
        candidates.append((parent.id, parent.attempts))
    for source_id, n in candidates:
        folder = attempt_folder(jobs_dir, source_id, n)
        if store is None and has_checkpoint(folder):
            return folder
        if store is not None and store.has_checkpoint(source_id, n):
            store.pull_resume(source_id, n, folder)
            return folder
    return None


def link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:       # another file system: a copy
        shutil.copy2(src, dst)


def prepare_attempt(folder: Path, source: Path | None) -> None:
    """Make ``folder`` (empty or absent) start where ``source``'s checkpoint left off."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    if source is None:
        return
    for p in (source / "checkpoint").iterdir():
        link(p, folder / "checkpoint" / p.name)
    link(source / "case.json", folder / "case.json")
    frames = json.loads((source / CHECKPOINT).read_text())["frame_index"]
    (folder / "frames").mkdir()
    with contextlib.ExitStack() as stack:
        result = None
        for k in range(frames):
            if frame_file(source, k).is_file():
                link(frame_file(source, k), frame_file(folder, k))
                continue
            if result is None:
                result = stack.enter_context(h5py.File(source / "result.h5", "r"))
            g = result[f"frames/{frame_name(k)}"]
            write_frame_file(frame_file(folder, k), k, float(g.attrs["time"]),
                             int(g.attrs["step"]), {n: d[...] for n, d in g.items()})


def keep_one_copy(folder: Path) -> None:
    """After a run: the frames live on in ``result.h5`` only."""
    if (folder / "result.h5").is_file():
        shutil.rmtree(folder / "frames", ignore_errors=True)
        shutil.rmtree(folder / "vtk", ignore_errors=True)


def remove_other_attempts(root: Path, keep: int) -> None:
    for n in attempts(root):
        if n != keep:
            shutil.rmtree(root / f"attempt-{n}", ignore_errors=True)


def folder_bytes(folder: Path) -> int:
    """Bytes on disk under ``folder``, each hard-linked file counted once."""
    seen, total = set(), 0
    for dirpath, _, names in os.walk(folder):
        for name in names:
            try:
                st = os.stat(os.path.join(dirpath, name))
            except FileNotFoundError:
                continue
            if (st.st_dev, st.st_ino) not in seen:
                seen.add((st.st_dev, st.st_ino))
                total += st.st_size
    return total


# Frames, from the frame files while running and from result.h5 afterwards -------------------
def frame_list(folder: Path) -> list[dict]:
    """``[{index, time}]`` of the frames written so far."""
    files = sorted((folder / "frames").glob("frame_*.h5"))
    if not files and (folder / "result.h5").is_file():
        with h5py.File(folder / "result.h5", "r") as f:
            return [{"index": int(n), "time": float(g.attrs["time"])}
                    for n, g in f["frames"].items()]
    out = []
    for p in files:
        with h5py.File(p, "r") as f:
            out += [{"index": int(n), "time": float(g.attrs["time"])}
                    for n, g in f["frames"].items()]
    return out


@contextlib.contextmanager
def open_frame(folder: Path, index: int):
    """The HDF5 group of frame ``index`` (None when there is no such frame)."""
    path = frame_file(folder, index)
    if not path.is_file():
        path = folder / "result.h5"
    if not path.is_file():
        yield None
        return
    with h5py.File(path, "r") as f:
        yield f.get(f"frames/{frame_name(index)}")


def build_vtk_zip(folder: Path) -> Path:
    """The ParaView collection of the job's frames as a zip in a temporary file (the caller
    deletes it): built from ``result.h5``, never stored beside it."""
    fd, name = tempfile.mkstemp(suffix=".zip", prefix="sph-vtk-")
    os.close(fd)
    with tempfile.TemporaryDirectory(prefix="sph-vtk-") as tmp:
        export_vtk(folder / "result.h5", Path(tmp))
        with zipfile.ZipFile(name, "w", zipfile.ZIP_STORED) as z:
            for p in sorted(Path(tmp).iterdir()):
                z.write(p, f"vtk/{p.name}")
    return Path(name)
