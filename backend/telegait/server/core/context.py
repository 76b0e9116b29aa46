"""The resources one process shares: configuration, database, blob store and queue."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

import telegait.server.models  # noqa: F401  (every mapper configured before first use)
from telegait.config import Settings
from telegait.server.core.blobs import BlobStore, LocalCopies, open_blob_store
from telegait.server.core.config import ServerConfig, resolve
from telegait.server.core.db import make_engine, make_sessionmaker
from telegait.server.core.queue import JobQueue


@dataclass
class ServerContext:
    config: ServerConfig

    @classmethod
    def from_settings(cls, settings: Settings | None = None) -> ServerContext:
        return cls(resolve(settings))

    @cached_property
    def engine(self) -> Engine:
        return make_engine(self.config.database_url)

    @cached_property
    def sessionmaker(self) -> sessionmaker[Session]:
        return make_sessionmaker(self.engine)

    @cached_property
    def blobs(self) -> BlobStore:
        s = self.config.settings
        return open_blob_store(self.config.blob_url, s.s3_endpoint_url, s.s3_region)

    @cached_property
    def local_copies(self) -> LocalCopies:
        """Recordings the API reads frames of, downloaded once per process."""
        return LocalCopies(self.blobs)

    @cached_property
    def queue(self) -> JobQueue:
        return JobQueue(self.config.queue_url)

    def close(self) -> None:
        if "engine" in self.__dict__:
            self.engine.dispose()
