"""The one configuration mechanism of TeleGait: environment variables and a ``.env`` file.

Every setting has a default that works on a fresh machine (the embedded mode). Override
with ``TELEGAIT_<NAME>`` environment variables; nested groups use ``__``
(e.g. ``TELEGAIT_SIMULATOR__SEED=7``).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class SimulatorDefaults(BaseModel):
    """Defaults of the demo's simulated data."""

    seed: int = 1
    duration_s: float = Field(20.0, gt=0, le=600)


class ServerSettings(BaseModel):
    """The processing service (``telegait serve``/``worker``; docs/service.md).

    Unset URLs default to the embedded mode under ``data_dir/server``: a SQLite database, a
    local blob folder and a SQLite queue. Production sets PostgreSQL, ``s3://`` and Redis.
    """

    environment: Literal["development", "test", "production"] = "development"
    database_url: str | None = Field(None, description="SQLAlchemy URL; default SQLite file")
    blob_url: str | None = Field(None, description="file:///folder or s3://bucket/prefix")
    s3_endpoint_url: str | None = Field(None, description="S3-compatible endpoint (MinIO)")
    s3_region: str = "us-east-1"
    queue_url: str | None = Field(None, description="sqlite:///file, redis://host/db, memory://")
    secret_key: SecretStr = SecretStr("change-me")
    session_ttl_s: int = Field(8 * 3600, gt=0)
    pairing_code_ttl_s: int = Field(15 * 60, gt=0)
    max_part_bytes: int = Field(64 << 20, gt=0, description="Largest uploaded part")
    max_recording_bytes: int = Field(8 << 30, gt=0, description="Largest recording")
    max_json_body_bytes: int = Field(1 << 20, gt=0)
    device_rate_per_s: float = Field(50.0, gt=0, description="Ingest requests per device")
    device_burst: int = Field(200, gt=0)
    workers: int = Field(2, ge=0, le=64, description="Worker processes of `telegait serve`")
    api_threads: int = Field(4, ge=1, le=256, description=(
        "Threads per API process running requests' work (their transactions) at once; further "
        "requests wait their turn (docs/service.md, Dashboard reads)"))  # fmt: skip
    job_lease_s: float = Field(30.0, gt=0, description="A job whose lease expires is re-run")
    job_max_attempts: int = Field(4, ge=1)
    job_retry_backoff_s: float = Field(5.0, ge=0, description="Doubles with every attempt")
    sweep_interval_s: float = Field(5.0, gt=0)
    pipeline: str = Field(
        "telegait.server.analyses.gait_pipeline:analyse_recording",
        description="module:function that analyses one recording (docs/service.md)",
    )
    dashboard_dir: Path | None = Field(
        None,
        description="The built dashboard to serve at /; default the repository's frontend/dist",
    )
    migrations_dir: Path | None = Field(
        None, description="Alembic's migrations folder; default the repository's migrations/"
    )


class Settings(BaseSettings):
    """Process-wide settings, read once per process by :func:`get_settings`."""

    model_config = SettingsConfigDict(
        env_prefix="TELEGAIT_", env_nested_delimiter="__", env_file=".env", extra="ignore"
    )

    data_dir: Path = Field(Path("demo-output"), description="Where the demo writes its files")
    log_level: str = Field("INFO", pattern="^(DEBUG|INFO|WARNING|ERROR)$")
    simulator: SimulatorDefaults = SimulatorDefaults()
    server: ServerSettings = ServerSettings()


@lru_cache
def get_settings() -> Settings:
    """The settings of this process (cached; tests build their own :class:`Settings`)."""
    return Settings()
