"""A request's transaction is committed before its answer leaves: a client acting on the
answer at once (the agent's next PUT, the clinician's next call) finds what it says exists.
With FastAPI's default dependency scope the commit ran after the response was sent: the cause
of the flaky kill -9 end-to-end test (a PUT answered "start the upload first")."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor

from telegait.server.core.db import after_commit
from telegait.server.core.deps import DbSession
from telegait.server.main import create_app


def test_the_routes_transaction_commits_before_the_response_starts(live_ctx):
    app = create_app(live_ctx)
    order: list[str] = []

    @app.post("/test-commit-order")
    def route(session: DbSession) -> dict:
        order.append("route")
        after_commit(session, lambda: order.append("committed"))
        return {}

    app.router.routes.insert(0, app.router.routes.pop())  # before the dashboard's catch-all

    async def receive():
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message):
        order.append(message["type"])

    scope = {
        "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST",
        "scheme": "http", "path": "/test-commit-order", "raw_path": b"/test-commit-order",
        "query_string": b"", "root_path": "", "client": ("127.0.0.1", 1), "server": ("t", 80),
        "headers": [],
    }  # fmt: skip
    # In a thread of its own: another test's event loop may be running in this one.
    with ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, app(scope, receive, send)).result()
    assert order == ["route", "committed", "http.response.start", "http.response.body"]
