"""The FastAPI application factory: routes under /api/v1, errors as JSON, the lease reaper."""

from __future__ import annotations

import logging
import re
import threading
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from server.api import catalog, health, jobs
from server.services import Services, build_services
from server.jobs import ApiError
from server.settings import Settings, get_settings

log = logging.getLogger("sph.server")
MAX_JSON_DEPTH = 64
_STRINGS = re.compile(rb'"(?:\\.|[^"\\])*"')
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_depth(body: bytes) -> int:
    depth = best = 0
    for c in _STRINGS.sub(b"", body).translate(None, _NOT_BRACKETS):
        depth += 1 if c in b"[{" else -1
        best = max(best, depth)
    return best


class BodyGuard:
    """Refuses over-large bodies (413) and over-deep JSON (400) before anything parses them."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "DELETE", "OPTIONS"):
            return await self.app(scope, receive, send)
        chunks, size = [], 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            chunks.append(msg.get("body", b""))
            size += len(chunks[-1])
            if size > self.max_bytes:
                return await JSONResponse({"detail": f"request body larger than "
                                           f"{self.max_bytes} bytes"}, 413)(scope, receive, send)
            if not msg.get("more_body"):
                break
        body = b"".join(chunks)
        if json_depth(body) > MAX_JSON_DEPTH:
            return await JSONResponse({"detail": f"JSON nested deeper than {MAX_JSON_DEPTH} "
                                       "levels"}, 400)(scope, receive, send)
        sent = False

        async def replay():
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        return await self.app(scope, replay, send)


def _field(loc) -> str:
    parts = [str(p) for p in loc if p not in ("body",)]
    return ".".join(parts) or "body"


def _validation_handler(request: Request, exc: RequestValidationError):
    errors = []
    for e in exc.errors():
        msg = e.get("msg", "is invalid")
        if e.get("type") == "json_invalid":
            msg = f"is not valid JSON ({e.get('ctx', {}).get('error', 'parse error')})"
        elif e.get("type") == "extra_forbidden":
            msg = "unknown field"
        elif msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        errors.append({"field": _field(e.get("loc", ())), "message": msg})
    return JSONResponse({"detail": errors}, 422)


def _api_error_handler(request: Request, exc: ApiError):
    return JSONResponse({"detail": exc.detail}, exc.status)


def _reaper(services: Services, stop: threading.Event):
    while not stop.wait(services.settings.reaper_every_s):
        try:
            services.jobs.reap()
        except Exception:  # the reaper must survive a database or broker outage
            log.exception("reaper pass failed")


def create_app(settings: Settings | None = None, reaper: bool = True) -> FastAPI:
    settings = settings or get_settings()
    services = build_services(settings)
    stop = threading.Event()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        thread = None
        if reaper:
            thread = threading.Thread(target=_reaper, args=(services, stop), daemon=True)
            thread.start()
        yield
        stop.set()

    app = FastAPI(title="SPH simulation service", version="0.1.0", lifespan=lifespan,
                  description="Weakly-compressible SPH with mDBC walls: submit cases, follow "
                              "probes live, download HDF5/VTK results, compare runs.")
    app.state.services = services
    for r in (jobs.router, catalog.router, health.router):
        app.include_router(r, prefix="/api/v1")
    app.add_exception_handler(ApiError, _api_error_handler)
    app.add_exception_handler(RequestValidationError, _validation_handler)
    web = settings.web_dir or Path(__file__).resolve().parent.parent / "web"
    if web.is_dir():
        app.mount("/", StaticFiles(directory=web, html=True), name="web")
    app.add_middleware(BodyGuard, max_bytes=settings.max_body_bytes)
    return app
