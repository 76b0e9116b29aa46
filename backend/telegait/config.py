"""The one configuration mechanism of TeleGait: environment variables and a ``.env`` file.

Every setting has a default that works on a fresh machine (the embedded mode). Override
with ``TELEGAIT_<NAME>`` environment variables; nested groups use ``__``
(e.g. ``TELEGAIT_SIMULATOR__SEED=7``).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import BaseModel, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class SimulatorDefaults(BaseModel):
    """Defaults of the demo's simulated data."""

    seed: int = 1
    duration_s: float = Field(20.0, gt=0, le=600)


class Settings(BaseSettings):
    """Process-wide settings, read once per process by :func:`get_settings`."""

    model_config = SettingsConfigDict(
        env_prefix="TELEGAIT_", env_nested_delimiter="__", env_file=".env", extra="ignore"
    )

    data_dir: Path = Field(Path("demo-output"), description="Where the demo writes its files")
    log_level: str = Field("INFO", pattern="^(DEBUG|INFO|WARNING|ERROR)$")
    simulator: SimulatorDefaults = SimulatorDefaults()


@lru_cache
def get_settings() -> Settings:
    """The settings of this process (cached; tests build their own :class:`Settings`)."""
    return Settings()
