"""A loopback TCP proxy that misbehaves on purpose: drops connections and truncates bodies
at random points, and can be slow.

It runs an asyncio loop in a thread. Each forwarded block (2 KiB) is cut with probability
``fault_rate`` (seeded), at most
``max_faults`` of them and only during the first ``fault_window_s`` seconds, so every test
ends: after that the proxy forwards faithfully.
"""

from __future__ import annotations

import asyncio
import random
import threading
import time
from dataclasses import dataclass, field


@dataclass
class ProxyStats:
    connections: int = 0
    faults: list[str] = field(default_factory=list)
    upstream_bytes: int = 0


class FlakyProxy:
    def __init__(self, target_port: int, *, seed: int = 0, fault_rate: float = 0.0,
                 max_faults: int = 0, fault_window_s: float = 60.0,
                 rate_bytes_s: float | None = None) -> None:  # fmt: skip
        self.target_port = target_port
        self.rng = random.Random(seed)
        self.fault_rate = fault_rate
        self.max_faults = max_faults
        self.fault_window_s = fault_window_s
        self.rate_bytes_s = rate_bytes_s
        self.stats = ProxyStats()
        self.port = 0
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._started = time.monotonic()
        self._server: asyncio.AbstractServer | None = None

    def __enter__(self) -> FlakyProxy:
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("proxy did not start")
        return self

    def __exit__(self, *exc) -> None:
        asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(10)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)

    async def _shutdown(self) -> None:
        if self._server is not None:
            self._server.close()
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._server = self._loop.run_until_complete(
            asyncio.start_server(self._handle, "127.0.0.1", 0)
        )
        self.port = self._server.sockets[0].getsockname()[1]
        self._started = time.monotonic()
        self._ready.set()
        self._loop.run_forever()

    def _cut_at(self, n: int, upstream: bool) -> int | None:
        """None, or how many bytes of this ``n``-byte block to forward before cutting."""
        if len(self.stats.faults) >= self.max_faults:
            return None
        if time.monotonic() - self._started > self.fault_window_s:
            return None
        if self.rng.random() >= self.fault_rate:
            return None
        keep = self.rng.randint(0, n - 1)
        self.stats.faults.append(f"{'request' if upstream else 'response'}@{keep}")
        return keep

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.stats.connections += 1
        try:
            up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.target_port)
        except OSError:
            writer.close()
            return
        tasks = [
            asyncio.ensure_future(self._pump(reader, up_writer, True)),
            asyncio.ensure_future(self._pump(up_reader, writer, False)),
        ]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for w in (writer, up_writer):
                w.close()

    async def _pump(self, src: asyncio.StreamReader, dst: asyncio.StreamWriter,
                    upstream: bool) -> None:  # fmt: skip
        while True:
            data = await src.read(2048)
            if not data:
                return
            keep = self._cut_at(len(data), upstream)
            if keep is not None:
                dst.write(data[:keep])
                await dst.drain()
                return  # cut: the connection closes mid-message
            dst.write(data)
            await dst.drain()
            if upstream:
                self.stats.upstream_bytes += len(data)
            if self.rate_bytes_s:
                await asyncio.sleep(len(data) / self.rate_bytes_s)
