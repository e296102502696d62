"""A study member's measurement, made by the worker that ran it (it has the files)."""

from __future__ import annotations

import logging
import traceback

from engine.study import StudySpec, measure_folder
from server.db import Database, Job, Study

log = logging.getLogger("sph.worker")


def measure_member(db: Database, job: Job, folder, succeeded: bool) -> dict:
    """``{figures, measured, metric_error}`` for the study's table; a measurement that fails
    is recorded as the member's metric error, it does not fail the job."""
    with db.session() as s:
        spec = StudySpec.model_validate_json(s.get(Study, job.study_id).spec_json)
    try:
        return measure_folder(spec.metric, folder, succeeded)
    except Exception as exc:   # e.g. no report.json after an engine error
        log.warning("job %s: not measured:\n%s", job.id, traceback.format_exc())
        return {"figures": None, "measured": None,
                "metric_error": f"cannot measure: {type(exc).__name__}: {exc}"}
