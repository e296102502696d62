"""Request and response models of the REST API (one family per resource)."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator

Tag = Annotated[str, StringConstraints(min_length=1, max_length=40,
                                       pattern=r"^[A-Za-z0-9_.:+-]+$")]
Tags = Annotated[list[Tag], Field(max_length=20, description="Labels to find the job by "
                                                              "(GET /jobs?tag=...).")]


class Strict(BaseModel):
    """Request bodies: unknown fields refused, and no coercion ("0.002" is not a number)."""
    model_config = ConfigDict(extra="forbid", strict=True)


class JobCreate(Strict):
    """A case to run: the engine's case as JSON or YAML, or a preset name with overrides."""
    case: dict[str, Any] | None = Field(None, description="A full case (engine schema).")
    preset: str | None = Field(None, max_length=80, description="A preset name (GET /presets).")
    overrides: dict[str, Any] = Field(default_factory=dict,
                                      description="Fields merged into the preset's case.")
    backend: Literal["cpu", "cuda", "auto"] = Field(
        "auto", description="cpu, cuda, or auto (default: the GPU queue when a GPU worker has "
                            "reported in the last 30 s, else the CPU queue). `sph run` on its "
                            "own defaults to cpu.")
    tags: Tags = Field(default_factory=list)

    @model_validator(mode="after")
    def _one_source(self):
        if (self.case is None) == (self.preset is None):
            raise ValueError("give exactly one of 'case' and 'preset'")
        if self.case is not None and self.overrides:
            raise ValueError("'overrides' go with 'preset', not with 'case'")
        return self


class FieldError(BaseModel):
    field: str
    message: str


class ErrorResponse(BaseModel):
    detail: str | list[FieldError]


class Progress(BaseModel):
    time: float = Field(description="Simulated time reached [s].")
    t_end: float = Field(description="End time [s].")
    fraction: float
    steps: int
    particles: int
    eta_s: float | None = Field(description="Estimated wall time left [s].")


class JobLinks(BaseModel):
    self: str
    events: str
    files: str
    probes: str
    cancel: str
    extend: str
    restart: str
    parent: str | None


class WorkerEstimate(BaseModel):
    us_per_particle_step: float | None = Field(description="Engine cost [us per particle-step].")
    run_s: float | None = Field(description="Estimated engine run time [s] (compilation and "
                                            "queueing not included); null when unknown.")
    source: str = Field(description="Where the cost per particle-step comes from.")


class Estimate(BaseModel):
    steps: int = Field(description="Time steps to the end time, from c0, h, CFL and the speed "
                                   "of water falling from the top of the fluid.")
    dt_s: float = Field(description="Estimated time step [s].")
    particles: int
    particle_steps: int
    workers: dict[str, WorkerEstimate] = Field(description="Per worker kind: cpu, gpu.")


class ExtendBody(Strict):
    t_end: float = Field(gt=0, allow_inf_nan=False, description="New end time [s].")


class TagsBody(Strict):
    tags: Tags


class JobPublic(BaseModel):
    id: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled"]
    name: str
    preset: str | None
    backend: str
    queue: str
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None
    progress: Progress
    verdict: str | None = Field(description="The engine's verdict: completed, diverged, "
                                            "cancelled.")
    message: str
    timings: dict[str, Any]
    attempts: int
    tags: list[str]
    changes: dict[str, Any] = Field(description="Fields that differ from the preset the job "
                                                "derives from, by dotted path.")
    parent_id: str | None = Field(description="The job this one continues (extend, restart).")
    continuation: Literal["extend", "restart"] | None
    estimate: Estimate | None = Field(description="Run-time estimate made at submission.")
    queue_position: int | None = Field(description="Place in its queue while queued (1: next).")
    storage_bytes: int = Field(description="Bytes its files keep on the server.")
    study_id: str | None = Field(None, description="The study this job is a member of.")
    links: JobLinks


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int
    limit: int
    offset: int


class FileInfo(BaseModel):
    name: str
    size: int | None
    content_type: str
    url: str


class CaseCheck(BaseModel):
    valid: bool
    errors: list[FieldError]
    particles: dict[str, Any] | None = None
    memory_bytes: int | None = None
    estimate: Estimate | None = None
    warnings: list[str] = Field(default_factory=list, description="What the user should know "
                                "before running it: a mesh turned inside out or of suspect "
                                "units, a sound speed taken from a thin body of water.")


class SceneShape(BaseModel):
    name: str
    kind: Literal["fluid", "solid"]
    type: str
    vertices: list[list[float]] | None = Field(None, description="3D: triangle corners [m].")
    faces: list[list[int]] | None = Field(None, description="3D: triangles, indices into "
                                                           "vertices.")
    outlines: list[list[list[float]]] | None = Field(None, description="2D: closed outlines "
                                                                       "(x, z) [m].")
    decimated: dict[str, int] | None = Field(None, description="Present when a large mesh was "
                                                               "simplified for the preview: "
                                                               "its triangles and those sent.")


class SceneProbe(BaseModel):
    name: str
    type: str
    position: list[float] | None = Field(None, description="A point probe's position [m].")
    line: list[list[float]] | None = Field(None, description="A water-height gauge's search "
                                                             "line: bottom and top [m].")


class CaseScene(BaseModel):
    """A case's geometry for a viewer, in metres (engine.scene.case_scene)."""
    dimension: int
    dp: float
    units: str
    domain: dict[str, list[float]]
    shapes: list[SceneShape]
    probes: list[SceneProbe]


class TokenCreate(Strict):
    label: str = Field("", max_length=80)
    user: str | None = Field(None, min_length=1, max_length=80, pattern=r"^[A-Za-z0-9_.@-]+$",
                             description="Admins only: create the token for this user (made if "
                                         "new).")


class TokenPublic(BaseModel):
    id: int
    user: str
    label: str
    created_at: dt.datetime
    last_used_at: dt.datetime | None
    revoked: bool


class TokenCreated(TokenPublic):
    token: str = Field(description="The token itself: shown once, stored only as a hash.")


class Me(BaseModel):
    name: str
    is_admin: bool
    used_bytes: int
    quota_bytes: int


class UserUpdate(Strict):
    is_admin: bool = False
    quota_bytes: int | None = Field(None, gt=0, le=2**60, description="Storage quota [bytes]; "
                                                                      "null: the default.")


# Studies ------------------------------------------------------------------------------------
class StudyColumn(BaseModel):
    key: str
    label: str
    unit: str


class StudyRow(BaseModel):
    index: int
    label: str
    values: dict[str, Any] = Field(description="The swept fields' values of this member.")
    job_id: str
    status: str
    verdict: str | None
    message: str
    particles: int | None
    steps: int | None
    device: str | None
    wall_time_s: float | None = Field(description="The member's whole run, compilation "
                                                  "included [s].")
    run_time_s: float | None = Field(description="Its time stepping: the cost the plot uses "
                                                 "[s].")
    dp: float | None
    errors: dict[str, float | None] = Field(description="Error per column (see columns).")
    pareto: list[str] = Field(description="Columns on whose error-cost Pareto front it is.")
    metric_error: str | None = Field(description="Why the member could not be measured.")
    finest: bool | None = None
    order: float | None = Field(None, description="Convergence: the observed order of its "
                                                  "group.")


class StudyTable(BaseModel):
    name: str
    metric: str
    fields: list[str]
    columns: list[StudyColumn]
    rows: list[StudyRow]


class StudyCounts(BaseModel):
    total: int
    queued: int
    running: int
    succeeded: int
    failed: int
    cancelled: int


class StudyMember(BaseModel):
    index: int
    job_id: str
    status: str
    link: str


class StudyLinks(BaseModel):
    self: str
    plot: str
    cancel: str


class StudyPublic(BaseModel):
    id: str
    name: str
    status: Literal["queued", "running", "completed", "partial", "failed", "cancelled"]
    backend: str
    created_at: dt.datetime
    finished_at: dt.datetime | None
    counts: StudyCounts
    spec: dict[str, Any] = Field(description="The study as submitted (defaults filled in).")
    table: StudyTable
    members: list[StudyMember]
    links: StudyLinks


class StudiesPublic(BaseModel):
    data: list[StudyPublic]
    count: int
    limit: int
    offset: int


class StudyField(BaseModel):
    path: str = Field(description="Dotted case path, as sweep.fields takes it.")
    value: Any = Field(description="Its value in the base case.")


class StudyFields(BaseModel):
    fields: list[StudyField]
