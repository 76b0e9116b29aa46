"""The server's view of :mod:`telegait.config`: resolved defaults and the production guard."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from telegait.config import ServerSettings, Settings, get_settings

PLACEHOLDER_SECRETS = frozenset({"change-me", "", "secret", "changeme"})


class ConfigurationError(RuntimeError):
    """Raised when the settings cannot run a server (e.g. a placeholder secret in production)."""


@dataclass(frozen=True)
class ServerConfig:
    """Server settings with every URL resolved (embedded defaults under ``data_dir/server``)."""

    settings: ServerSettings
    database_url: str
    blob_url: str
    queue_url: str
    pipeline: str

    @property
    def secret_key(self) -> bytes:
        return self.settings.secret_key.get_secret_value().encode()


def resolve(settings: Settings | None = None) -> ServerConfig:
    """Resolve the server configuration and refuse placeholder secrets outside development."""
    settings = settings or get_settings()
    server = settings.server
    base = Path(settings.data_dir).resolve() / "server"
    secret = server.secret_key.get_secret_value()
    if server.environment == "production" and (secret in PLACEHOLDER_SECRETS or len(secret) < 16):
        raise ConfigurationError(
            "TELEGAIT_SERVER__SECRET_KEY is a placeholder or shorter than 16 characters; "
            "set a random secret before running in production"
        )
    return ServerConfig(
        settings=server,
        database_url=server.database_url or f"sqlite:///{base / 'telegait.db'}",
        blob_url=server.blob_url or (base / "blobs").as_uri(),
        queue_url=server.queue_url or f"sqlite:///{base / 'queue.db'}",
        pipeline=server.pipeline,
    )
