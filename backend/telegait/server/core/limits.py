"""Request limits: body size (413 before the body is read) and a per-device rate (429)."""

from __future__ import annotations

import threading
import time

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from telegait.server.core.errors import TooManyRequests


class TokenBucket:
    """``rate_per_s`` requests per second per key with bursts of ``burst`` (in this process)."""

    def __init__(self, rate_per_s: float, burst: int) -> None:
        self.rate_per_s, self.burst = rate_per_s, burst
        self._state: dict[str, tuple[float, float]] = {}
        self._lock = threading.Lock()

    def check(self, key: str) -> None:
        now = time.monotonic()
        with self._lock:
            tokens, last = self._state.get(key, (float(self.burst), now))
            tokens = min(self.burst, tokens + (now - last) * self.rate_per_s)
            if tokens < 1.0:
                retry_s = (1.0 - tokens) / self.rate_per_s
                self._state[key] = (tokens, now)
                raise TooManyRequests(
                    f"more than {self.rate_per_s:g} requests per second from this device; "
                    f"retry after {retry_s:.2f} s",
                    headers={"Retry-After": str(max(1, round(retry_s)))},
                )
            self._state[key] = (tokens - 1.0, now)


class BodyLimitMiddleware:
    """Refuse bodies over a limit: ``part_bytes`` for part uploads, ``json_bytes`` otherwise."""

    def __init__(self, app: ASGIApp, *, json_bytes: int, part_bytes: int) -> None:
        self.app, self.json_bytes, self.part_bytes = app, json_bytes, part_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.part_bytes if "/parts/" in scope["path"] else self.json_bytes
        headers = dict(scope["headers"])
        length = headers.get(b"content-length")
        if length is not None:
            try:
                too_big = int(length) > limit
            except ValueError:
                too_big = False
            if too_big:
                await _too_large(send, limit)
                return
        received = 0

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise _BodyTooLarge
            return message

        try:
            await self.app(scope, limited_receive, send)
        except _BodyTooLarge:
            await _too_large(send, limit)


class _BodyTooLarge(Exception):
    pass


async def _too_large(send: Send, limit: int) -> None:
    import json

    body = json.dumps(
        {"error": "payload_too_large", "detail": f"the body is over the limit of {limit} bytes"}
    ).encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})  # fmt: skip
    await send({"type": "http.response.body", "body": body})
