"""The FastAPI application factory: routes under /api/v1, errors as JSON, the lease reaper."""

from __future__ import annotations

import logging
import threading
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from server.api import catalog, health, jobs, studies, tokens
from server.bodies import BodyGuard
from server.services import Services, build_services
from server.jobs import ApiError
from server.settings import Settings, get_settings

log = logging.getLogger("sph.server")
STATIC = Path(__file__).resolve().parent / "static"


def _field(loc) -> str:
    parts = [str(p) for p in loc if p not in ("body",)]
    return ".".join(parts) or "body"


def _validation_handler(request: Request, exc: RequestValidationError):
    errors = []
    for e in exc.errors():
        msg = e.get("msg", "is invalid")
        if e.get("type") == "extra_forbidden":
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


def _offline_docs(app: FastAPI) -> None:
    """``/docs`` from the vendored Swagger UI (``static/swagger-ui``): no CDN, works offline."""
    app.mount("/docs-assets", StaticFiles(directory=STATIC / "swagger-ui"), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    def docs():
        return get_swagger_ui_html(openapi_url=app.openapi_url, title=f"{app.title} - API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/docs-assets/favicon-32x32.png")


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
                  docs_url=None, redoc_url=None,
                  description="Weakly-compressible SPH with mDBC walls: submit cases, follow "
                              "probes live, download HDF5/VTK results, compare runs.")
    app.state.services = services
    for r in (jobs.router, studies.router, catalog.router, tokens.router, health.router):
        app.include_router(r, prefix="/api/v1")
    _offline_docs(app)
    app.add_exception_handler(ApiError, _api_error_handler)
    app.add_exception_handler(RequestValidationError, _validation_handler)
    web = settings.web_dir or Path(__file__).resolve().parent.parent / "web"
    if web.is_dir():
        app.mount("/", StaticFiles(directory=web, html=True), name="web")
    app.add_middleware(BodyGuard, max_bytes=settings.max_body_bytes)
    return app
