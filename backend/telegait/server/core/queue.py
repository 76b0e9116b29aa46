"""Delivery of job ids through huey (SQLite file embedded, Redis for scale-out, memory in tests).

The queue only delivers; the ``jobs`` table is the durable record (state, attempts, lease).
A message lost with a killed worker is re-delivered by the sweeper (:mod:`..jobs.worker`).
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from pathlib import Path
from urllib.parse import urlparse

from huey import MemoryHuey, RedisHuey, SqliteHuey
from huey.api import Huey

ACTOR_NAME = "jobs.run"


def make_huey(url: str) -> Huey:
    """A huey instance for ``sqlite:///file``, ``redis://host:port/db`` or ``memory://``."""
    parsed = urlparse(url)
    if parsed.scheme == "sqlite":
        path = Path(url.split(":///", 1)[1])
        path.parent.mkdir(parents=True, exist_ok=True)
        return SqliteHuey("telegait", filename=str(path), results=False)
    if parsed.scheme in ("redis", "rediss"):
        return RedisHuey("telegait", url=url, results=False)
    if parsed.scheme == "memory":
        return MemoryHuey("telegait", results=False)
    raise ValueError(f"queue_url must be sqlite:///, redis:// or memory://, got {url!r}")


class JobQueue:
    """Enqueue job ids; a worker binds :attr:`handler` to run them."""

    def __init__(self, url: str, handler: Callable[[str], None] | None = None) -> None:
        self.url = url
        self.huey = make_huey(url)
        self.handler = handler or _no_handler
        self._task = self.huey.task(name=ACTOR_NAME)(self._run)

    def _run(self, job_id: str) -> None:
        self.handler(job_id)

    def enqueue(self, job_id: uuid.UUID) -> None:
        self._task(str(job_id))

    def pending_job_ids(self) -> list[str]:
        """Ids of messages waiting in the queue (for tests and ``telegait jobs``)."""
        return [task.args[0] for task in self.huey.pending()]


def _no_handler(job_id: str) -> None:
    raise RuntimeError(f"job {job_id} delivered to a process that is not a worker")
