"""Upload spooled recordings with the service's resumable, part-by-part protocol.

Protocol (backend/telegait/server/recordings/router.py, docs/service.md), device token in
``Authorization: Bearer``:

1. ``POST /api/v1/ingest/recordings`` ``{recording_uid, kind, recorded_at, size_bytes}``:
   201 new, 200 resumed; the answer lists the parts the server already holds (kind, index,
   sha256).
2. ``PUT /api/v1/ingest/recordings/{uid}/parts/{kind}/{index}`` with the part's exact bytes
   and ``X-Content-SHA256``, for each part the server lacks: 201 stored, 200 already there
   with this checksum (so repeating a PUT whose answer was lost is harmless).
3. ``GET /api/v1/ingest/recordings/{uid}``: the server's list is compared with every local
   part's checksum.
4. ``POST /api/v1/ingest/recordings/{uid}/finish``: the server assembles and verifies the
   file (202, idempotent). Only then is the local copy deleted.

Any network error, 5xx or 429 ends the attempt; the next attempt starts again at step 1, so
an upload resumes after a dropped connection, a server restart or the agent being killed.
Attempts are spaced by exponential backoff with full jitter.
"""

from __future__ import annotations

import logging
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

import httpx

from telegait.recording import iter_parts
from telegait_agent.config import DeviceCredentials
from telegait_agent.errors import AgentError, TokenRevokedError
from telegait_agent.spool import Spool, SpoolEntry

log = logging.getLogger("telegait_agent.uploader")

INGEST = "/api/v1/ingest/recordings"
ProgressCallback = Callable[[int, int], None]


class TransientUploadError(AgentError):
    """Worth retrying: the network, a restarting server, a rate limit."""

    def __init__(self, message: str, retry_after_s: float | None = None) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class RecordingRejectedError(AgentError):
    """The service refuses this recording for good (kept locally for support)."""


@dataclass(frozen=True)
class Backoff:
    """Exponential backoff with full jitter: attempt k waits U(0, min(cap, base * 2**k))."""

    base_s: float = 1.0
    cap_s: float = 300.0

    def delay_s(self, attempt: int, rng: random.Random) -> float:
        return rng.uniform(0.0, min(self.cap_s, self.base_s * 2.0 ** min(attempt, 30)))


def _detail(response: httpx.Response) -> str:
    try:
        body = response.json()
    except ValueError:
        return response.text[:300] or response.reason_phrase
    detail = body.get("detail") if isinstance(body, dict) else body
    if isinstance(detail, dict):
        detail = detail.get("message", detail)
    return str(detail if detail is not None else body)


class Uploader:
    """One device's uploads; ``client`` is injectable (tests), else built from ``creds``."""

    def __init__(
        self,
        creds: DeviceCredentials,
        *,
        client: httpx.Client | None = None,
        timeout_s: float = 60.0,
    ) -> None:
        self.creds = creds
        self.client = client or httpx.Client(
            base_url=creds.server_url.rstrip("/"),
            timeout=httpx.Timeout(timeout_s, connect=10.0),
        )
        self.client.headers["Authorization"] = f"Bearer {creds.token}"

    def close(self) -> None:
        self.client.close()

    def _call(self, method: str, url: str, **kwargs) -> httpx.Response:
        try:
            response = self.client.request(method, url, **kwargs)
        except httpx.TransportError as exc:
            raise TransientUploadError(f"network problem: {type(exc).__name__}: {exc}") from None
        if response.status_code == 401:
            raise TokenRevokedError()
        if response.status_code == 429 or response.status_code >= 500:
            retry_after = response.headers.get("Retry-After")
            raise TransientUploadError(
                f"the service is busy or restarting ({response.status_code})",
                float(retry_after) if retry_after and retry_after.isdigit() else None,
            )
        return response

    def _json(self, response: httpx.Response) -> dict:
        try:
            return response.json()
        except ValueError:
            raise TransientUploadError("the answer was cut off") from None

    def attempt(self, entry: SpoolEntry, on_progress: ProgressCallback | None = None) -> str:
        """One pass of the protocol; returns the service's recording id once it is complete.

        Raises ``TransientUploadError`` (retry later), ``RecordingRejectedError`` (give up on
        this recording) or ``TokenRevokedError`` (stop everything).
        """
        uid, total = entry.uid, entry.meta.size_bytes
        r = self._call("POST", INGEST, json={"recording_uid": uid, "kind": entry.meta.kind,
                                             "recorded_at": entry.meta.recorded_at,
                                             "size_bytes": total})  # fmt: skip
        if r.status_code not in (200, 201):
            raise RecordingRejectedError(f"the service refused the upload: {_detail(r)}")
        status = self._json(r)
        if status.get("state") != "complete":
            self._send_missing(entry, status, on_progress)
            status = self._json(self._call("GET", f"{INGEST}/{uid}"))
            self._check_all_confirmed(entry, status)
        r = self._call("POST", f"{INGEST}/{uid}/finish")
        if r.status_code == 409:
            raise TransientUploadError(f"the service lacks parts: {_detail(r)}")
        if r.status_code == 404:
            raise TransientUploadError("the service forgot this upload; starting it again")
        if r.status_code != 202:
            raise RecordingRejectedError(f"the service refused the recording: {_detail(r)}")
        done = self._json(r)
        if done.get("state") != "complete":
            raise TransientUploadError("the service has not completed the recording yet")
        if on_progress:
            on_progress(total, total)
        return str(done["recording_id"])

    def _send_missing(self, entry: SpoolEntry, status: dict,
                      on_progress: ProgressCallback | None) -> None:  # fmt: skip
        have = {(p["kind"], p["index"]): p["sha256"] for p in status.get("parts", [])}
        sent = 0
        for part in iter_parts(entry.recording):
            known = have.get((part.kind, part.index))
            if known is not None and known != part.sha256:
                raise RecordingRejectedError(
                    f"the service holds another version of {part.kind} {part.index}"
                )
            if known is None:
                self._put(entry.uid, part)
            sent += len(part.data)
            if on_progress:
                on_progress(sent, entry.meta.size_bytes)

    def _put(self, uid: str, part) -> None:
        r = self._call(
            "PUT", f"{INGEST}/{uid}/parts/{part.kind}/{part.index}", content=part.data,
            headers={"X-Content-SHA256": part.sha256, "Content-Type": "application/octet-stream"},
        )  # fmt: skip
        if r.status_code in (200, 201):
            receipt = self._json(r)
            if receipt.get("sha256") != part.sha256:
                raise TransientUploadError(f"{part.kind} {part.index}: checksum not confirmed")
            log.debug("part %s %s %s", part.kind, part.index, r.status_code)
            return
        if r.status_code == 404:
            raise TransientUploadError("the service forgot this upload; starting it again")
        if r.status_code == 409 and "retry" in _detail(r):
            raise TransientUploadError(f"{part.kind} {part.index}: {_detail(r)}")
        raise RecordingRejectedError(
            f"the service refused {part.kind} {part.index} ({r.status_code}): {_detail(r)}"
        )

    def _check_all_confirmed(self, entry: SpoolEntry, status: dict) -> None:
        have = {(p["kind"], p["index"]): p["sha256"] for p in status.get("parts", [])}
        for part in iter_parts(entry.recording):
            if have.get((part.kind, part.index)) != part.sha256:
                raise TransientUploadError(f"the service has not confirmed {part.kind} "
                                           f"{part.index}")  # fmt: skip


@dataclass
class SyncReport:
    uploaded: list[str]
    rejected: list[tuple[str, str]]
    waiting: list[tuple[str, str]]


class _Reached:
    """Progress callback that remembers how far the attempt got."""

    def __init__(self, forward: ProgressCallback | None) -> None:
        self.done = 0
        self.forward = forward

    def __call__(self, done: int, total: int) -> None:
        self.done = done
        if self.forward:
            self.forward(done, total)


def upload_entry(
    uploader: Uploader,
    spool: Spool,
    entry: SpoolEntry,
    *,
    backoff: Backoff = Backoff(),
    deadline_s: float = 600.0,
    max_attempts: int = 50,
    rng: random.Random | None = None,
    sleep: Callable[[float], None] = time.sleep,
    on_progress: ProgressCallback | None = None,
) -> str:
    """Upload one entry, retrying transient failures; confirm it in the spool on success.

    The backoff restarts whenever an attempt got further than the one before, so a flaky
    but working network is not punished. Raises the last ``TransientUploadError`` once
    ``deadline_s`` or ``max_attempts`` is used up (the entry stays queued).
    """
    rng = rng or random.Random()
    end = time.monotonic() + deadline_s
    failures = 0
    best = -1
    for _ in range(max_attempts):
        reached = _Reached(on_progress)
        try:
            recording_id = uploader.attempt(entry, reached)
        except TransientUploadError as exc:
            spool.note_attempt(entry, str(exc))
            log.info("upload of %s interrupted: %s", entry.uid, exc)
            failures = 0 if reached.done > best else failures + 1
            best = max(best, reached.done)
            wait = exc.retry_after_s or backoff.delay_s(failures, rng)
            if time.monotonic() + wait > end:
                raise
            sleep(wait)
            continue
        spool.confirm(entry, recording_id)
        log.info("uploaded %s as %s", entry.uid, recording_id)
        return recording_id
    raise TransientUploadError(f"gave up after {max_attempts} attempts; will try again later")


def sync(
    uploader: Uploader,
    spool: Spool,
    **kwargs,
) -> SyncReport:
    """Upload every waiting entry; a refused one moves to ``rejected/``.

    ``TokenRevokedError`` propagates at once (nothing else can succeed).
    """
    report = SyncReport([], [], [])
    for entry in spool.entries():
        if entry.uid in spool.uploaded_uids():  # confirmed, then killed before deleting
            spool.forget(entry)
            continue
        try:
            upload_entry(uploader, spool, entry, **kwargs)
        except RecordingRejectedError as exc:
            spool.reject(entry, str(exc))
            log.warning("recording %s rejected: %s", entry.uid, exc)
            report.rejected.append((entry.uid, str(exc)))
            continue
        except TransientUploadError as exc:
            report.waiting.append((entry.uid, str(exc)))
            continue
        report.uploaded.append(entry.uid)
    return report
