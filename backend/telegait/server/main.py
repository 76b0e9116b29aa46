"""The FastAPI application: ``create_app(ctx)``; served by ``telegait serve`` (uvicorn)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from anyio import to_thread
from fastapi import FastAPI
from fastapi.responses import FileResponse

from telegait.config import ServerSettings
from telegait.server.accounts.router import router as accounts_router
from telegait.server.analyses.router import agent as agent_analyses_router
from telegait.server.analyses.router import router as analyses_router
from telegait.server.audit.router import router as audit_router
from telegait.server.core.context import ServerContext
from telegait.server.core.errors import NotFound, install_handlers
from telegait.server.core.limits import BodyLimitMiddleware, TokenBucket
from telegait.server.devices.router import router as devices_router
from telegait.server.patients.router import router as patients_router
from telegait.server.recordings.router import ingest as ingest_router
from telegait.server.recordings.router import router as recordings_router

API_VERSION = "1.0.0"


def create_app(ctx: ServerContext | None = None) -> FastAPI:
    """The API with every router, the error handlers and the request limits."""
    ctx = ctx or ServerContext.from_settings()
    s = ctx.config.settings

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        # The thread pool that runs every sync route (and the session's end of an async one):
        # a few threads, not anyio's 40. Requests beyond them wait in the event loop, in order,
        # instead of contending for the GIL and for PostgreSQL's CPU: with 4 (2 API processes
        # on 2 CPUs, 20 readers) the dashboard reads' p95 was 79-100 ms against 98-130 ms with
        # 40 in the same minutes (bench/results/service.md).
        to_thread.current_default_thread_limiter().total_tokens = s.api_threads
        yield

    app = FastAPI(
        title="TeleGait processing service",
        version=API_VERSION,
        description="Ingest for capture agents, results for the dashboard and integrations.",
        lifespan=lifespan,
    )
    app.state.ctx = ctx
    app.state.rate_limiter = TokenBucket(s.device_rate_per_s, s.device_burst)
    install_handlers(app)
    for router in (accounts_router, patients_router, devices_router, ingest_router,
                   recordings_router, analyses_router, agent_analyses_router,
                   audit_router):  # fmt: skip
        app.include_router(router)

    @app.get("/healthz", operation_id="health", tags=["health"])
    def health() -> dict[str, str]:
        """Liveness: the process answers."""
        return {"status": "ok"}

    app.add_middleware(BodyLimitMiddleware, json_bytes=s.max_json_body_bytes,
                       part_bytes=s.max_part_bytes)  # fmt: skip
    _serve_dashboard(app, s)
    return app


DASHBOARD_DIR = Path(__file__).resolve().parents[3] / "frontend" / "dist"


def _serve_dashboard(app: FastAPI, s: ServerSettings) -> None:
    """The built dashboard (frontend/dist) at /, index.html for its client routes (last route)."""
    root = (s.dashboard_dir or DASHBOARD_DIR).resolve()
    if not (root / "index.html").is_file():
        return

    @app.get("/{path:path}", include_in_schema=False)
    def dashboard(path: str) -> FileResponse:
        if path.split("/", 1)[0] in ("api", "healthz", "docs", "openapi.json"):
            raise NotFound("no such route")
        file = (root / path).resolve()
        if path and file.is_file() and file.is_relative_to(root):
            cache = "public, max-age=31536000, immutable" if path.startswith("assets/") else None
            return FileResponse(file, headers={"Cache-Control": cache} if cache else None)
        return FileResponse(root / "index.html", headers={"Cache-Control": "no-cache"})
