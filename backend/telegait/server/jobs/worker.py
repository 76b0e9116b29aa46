"""The worker: claims a delivered job, keeps its lease alive, runs its actor, records the end.

At least once: a job is finished even if its worker is killed (``kill -9``): the lease
expires and the sweeper of any live worker re-sends it. Idempotent: actors check state first
and results are unique per (recording, pipeline version), so finishing twice stores one result.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from collections.abc import Callable

from huey.consumer import Consumer

from telegait.recording import RecordingError
from telegait.server.core.context import ServerContext
from telegait.server.jobs import service as jobs_service
from telegait.server.jobs.models import Job

log = logging.getLogger("telegait.server.worker")

Actor = Callable[..., None]


class JobFailure(Exception):
    """A failure a clinician can read; ``retry=False`` when trying again cannot help."""

    def __init__(self, reason: str, *, retry: bool = False) -> None:
        super().__init__(reason)
        self.reason, self.retry = reason, retry


class LostLease(Exception):
    """The job was taken over by another worker while this one ran it."""


def actors() -> dict[str, Actor]:
    """Actor name (``domain.verb``) -> function(ctx, *, session, job)."""
    from telegait.server.analyses import tasks as analyses_tasks
    from telegait.server.recordings import tasks as recordings_tasks

    return {**recordings_tasks.ACTORS, **analyses_tasks.ACTORS}


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{threading.get_ident()}"


class _Heartbeat(threading.Thread):
    def __init__(self, ctx: ServerContext, job_id: uuid.UUID, worker: str) -> None:
        super().__init__(daemon=True)
        self.ctx, self.job_id, self.worker = ctx, job_id, worker
        self.stop = threading.Event()
        self.lost = False

    def run(self) -> None:
        lease_s = self.ctx.config.settings.job_lease_s
        while not self.stop.wait(lease_s / 3):
            with self.ctx.sessionmaker.begin() as s:
                if not jobs_service.heartbeat(
                    session=s, job_id=self.job_id, worker=self.worker, lease_s=lease_s
                ):
                    self.lost = True
                    return


def run_job(ctx: ServerContext, job_id: str | uuid.UUID) -> str | None:
    """Run one delivered job; returns its new state, or None if there was nothing to do."""
    job_id = uuid.UUID(str(job_id))
    settings = ctx.config.settings
    worker = worker_name()
    with ctx.sessionmaker.begin() as s:
        if not jobs_service.claim(
            session=s, job_id=job_id, worker=worker, lease_s=settings.job_lease_s
        ):
            return None
    beat = _Heartbeat(ctx, job_id, worker)
    beat.start()
    try:
        with ctx.sessionmaker.begin() as s:
            job = s.get(Job, job_id)
            actor = actors().get(job.kind)
            if actor is None:
                raise JobFailure(f"unknown job kind {job.kind!r}")
            actor(ctx, session=s, job=job)
            if beat.lost or not jobs_service.succeed(session=s, job_id=job_id, worker=worker):
                raise LostLease(str(job_id))
        return "succeeded"
    except LostLease:
        log.warning("job %s was taken over by another worker; result discarded", job_id)
        return None
    except JobFailure as exc:
        return _record_failure(ctx, job_id, worker, exc.reason, exc.retry)
    except RecordingError as exc:
        return _record_failure(ctx, job_id, worker, f"the recording cannot be read: {exc}", False)
    except Exception as exc:  # any other error may be transient: retry with backoff
        log.exception("job %s failed", job_id)
        return _record_failure(ctx, job_id, worker, f"{type(exc).__name__}: {exc}", True)
    finally:
        beat.stop.set()
        beat.join()


def _record_failure(ctx: ServerContext, job_id: uuid.UUID, worker: str, reason: str,
                    retry: bool) -> str | None:  # fmt: skip
    with ctx.sessionmaker.begin() as s:
        return jobs_service.fail(
            session=s, job_id=job_id, worker=worker, reason=reason[:4000], retry=retry,
            backoff_s=ctx.config.settings.job_retry_backoff_s,
        )  # fmt: skip


def sweep_once(ctx: ServerContext) -> list[uuid.UUID]:
    """Re-send jobs whose lease expired or whose retry is due; returns their ids."""
    with ctx.sessionmaker.begin() as s:
        ids = jobs_service.due_for_delivery(session=s, lease_s=ctx.config.settings.job_lease_s)
    for job_id in ids:
        ctx.queue.enqueue(job_id)
    return ids


class Sweeper(threading.Thread):
    def __init__(self, ctx: ServerContext) -> None:
        super().__init__(daemon=True, name="telegait-sweeper")
        self.ctx = ctx
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.wait(self.ctx.config.settings.sweep_interval_s):
            try:
                ids = sweep_once(self.ctx)
                if ids:
                    log.info("re-sent %d jobs", len(ids))
            except Exception:  # the database may be briefly unavailable: try next round
                log.exception("sweep failed")


def run_worker(ctx: ServerContext, *, threads: int = 1) -> None:
    """Consume jobs until interrupted (SIGINT/SIGTERM): ``telegait worker``."""
    ctx.queue.handler = lambda job_id: _run_delivered(ctx, job_id)
    sweeper = Sweeper(ctx)
    sweeper.start()
    consumer = Consumer(ctx.queue.huey, workers=threads, worker_type="thread", periodic=False,
                        initial_delay=0.05, max_delay=0.5)  # fmt: skip
    try:
        consumer.run()
    finally:
        sweeper.stop.set()


def _run_delivered(ctx: ServerContext, job_id: str) -> None:
    log.info("job %s -> %s", job_id, run_job(ctx, job_id))
