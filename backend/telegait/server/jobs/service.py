"""Jobs: create (enqueued after commit), claim with a lease, heartbeat, finish, retry, sweep.

Every transition is one conditional ``UPDATE`` so two workers never both own a job, and a
redelivered message for a job that is done (or owned by a live worker) does nothing.
"""

from __future__ import annotations

import datetime as dt
import uuid
from typing import Any

from sqlalchemy import or_, select, update
from sqlalchemy.orm import Session

from telegait.server.core.db import after_commit, utcnow
from telegait.server.core.queue import JobQueue
from telegait.server.jobs.models import Job


def create_job(
    *,
    session: Session,
    queue: JobQueue,
    kind: str,
    max_attempts: int,
    recording_id: uuid.UUID | None = None,
    args: dict[str, Any] | None = None,
) -> Job:
    """Add a queued job; its id is enqueued only once the transaction commits."""
    job = Job(
        id=uuid.uuid4(), kind=kind, recording_id=recording_id, args=args or {},
        max_attempts=max_attempts, enqueued_at=utcnow(),
    )  # fmt: skip
    session.add(job)
    session.flush()
    after_commit(session, lambda: queue.enqueue(job.id))
    return job


def claim(*, session: Session, job_id: uuid.UUID, worker: str, lease_s: float) -> bool:
    """Take a queued job (or one whose owner's lease expired); False if not available now."""
    now = utcnow()
    result = session.execute(
        update(Job)
        .where(
            Job.id == job_id,
            or_(
                (Job.state == "queued") & (Job.next_attempt_at <= now),
                (Job.state == "running") & (Job.lease_until < now),
            ),
        )
        .values(
            state="running",
            attempts=Job.attempts + 1,
            worker=worker,
            lease_until=now + dt.timedelta(seconds=lease_s),
        )
    )
    return result.rowcount == 1


def heartbeat(*, session: Session, job_id: uuid.UUID, worker: str, lease_s: float) -> bool:
    """Extend the lease of a job this worker owns; False when the job was taken over."""
    result = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.state == "running")
        .values(lease_until=utcnow() + dt.timedelta(seconds=lease_s))
    )
    return result.rowcount == 1


def succeed(*, session: Session, job_id: uuid.UUID, worker: str) -> bool:
    """Mark the job done, in the transaction that stored its result; False if not the owner."""
    result = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.state == "running")
        .values(state="succeeded", finished_at=utcnow(), lease_until=None, last_error=None)
    )
    return result.rowcount == 1


def fail(
    *, session: Session, job_id: uuid.UUID, worker: str, reason: str, retry: bool,
    backoff_s: float,
) -> str | None:  # fmt: skip
    """Record a failed attempt: queued again after a backoff, or failed for good.

    Returns the new state, or None when this worker no longer owns the job.
    """
    job = session.get(Job, job_id, with_for_update=True, populate_existing=True)
    if job is None or job.worker != worker or job.state != "running":
        return None
    job.last_error = reason
    job.lease_until = None
    if retry and job.attempts < job.max_attempts:
        job.state = "queued"
        job.next_attempt_at = utcnow() + dt.timedelta(seconds=backoff_s * 2 ** (job.attempts - 1))
        job.enqueued_at = None
    else:
        job.state = "failed"
        job.finished_at = utcnow()
        if retry:
            job.last_error = f"gave up after {job.attempts} attempts; last error: {reason}"
    session.flush()
    return job.state


def due_for_delivery(*, session: Session, lease_s: float, limit: int = 100) -> list[uuid.UUID]:
    """Mark and return jobs whose message may be lost: expired leases, due retries, stale queue.

    A queued job enqueued more than one lease ago without being claimed is re-sent too (its
    message went with a killed worker). Duplicate messages are harmless (:func:`claim`).
    """
    now = utcnow()
    stale = now - dt.timedelta(seconds=lease_s)
    ids = list(
        session.scalars(
            select(Job.id)
            .where(
                or_(
                    (Job.state == "running") & (Job.lease_until < now),
                    (Job.state == "queued")
                    & (Job.next_attempt_at <= now)
                    & (or_(Job.enqueued_at.is_(None), Job.enqueued_at < stale)),
                )
            )
            .limit(limit)
        )
    )
    if ids:
        session.execute(update(Job).where(Job.id.in_(ids)).values(enqueued_at=now))
    return ids


def requeue(*, session: Session, queue: JobQueue, job: Job) -> None:
    """Queue a finished job again (reprocessing), enqueued after commit."""
    job.state, job.attempts, job.last_error = "queued", 0, None
    job.next_attempt_at = job.enqueued_at = utcnow()
    job.finished_at = None
    session.flush()
    after_commit(session, lambda: queue.enqueue(job.id))
