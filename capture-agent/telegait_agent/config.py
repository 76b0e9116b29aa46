"""Where the agent keeps its things, and the device credentials.

Everything lives in one folder (``AgentPaths.root``): the platform's user config folder
(``platformdirs.user_config_dir("telegait-agent")``) unless ``TELEGAIT_AGENT_HOME`` or the
``--home`` option says otherwise; tests inject a temporary folder.

```
device.json      server URL and device token (mode 0600)
scene.json       the home's last scene calibration
spool/           finished recordings waiting for upload (see spool.py)
rejected/        recordings the service refused, kept for support
uploaded.jsonl   one line per recording the service confirmed
agent.log        log file for support
```
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import platformdirs

from telegait_agent.errors import AgentError, NotPairedError

HOME_ENV = "TELEGAIT_AGENT_HOME"


def default_root() -> Path:
    env = os.environ.get(HOME_ENV)
    if env:
        return Path(env)
    return Path(platformdirs.user_config_dir("telegait-agent", appauthor=False))


@dataclass(frozen=True)
class AgentPaths:
    root: Path

    @property
    def device(self) -> Path:
        return self.root / "device.json"

    @property
    def scene(self) -> Path:
        return self.root / "scene.json"

    @property
    def spool(self) -> Path:
        return self.root / "spool"

    @property
    def rejected(self) -> Path:
        return self.root / "rejected"

    @property
    def uploaded(self) -> Path:
        return self.root / "uploaded.jsonl"

    @property
    def log(self) -> Path:
        return self.root / "agent.log"

    @property
    def work(self) -> Path:
        """Recordings being written (same file system as the spool, so moves are atomic)."""
        return self.root / "work"

    def ensure(self) -> AgentPaths:
        for d in (self.root, self.spool, self.rejected, self.work):
            d.mkdir(parents=True, exist_ok=True, mode=0o700)
        return self


@dataclass(frozen=True)
class DeviceCredentials:
    server_url: str
    token: str
    device_id: str
    patient_id: str

    def to_dict(self) -> dict[str, str]:
        return {"server_url": self.server_url, "token": self.token,
                "device_id": self.device_id, "patient_id": self.patient_id}  # fmt: skip


def write_private(path: Path, text: str) -> None:
    """Write ``text`` atomically to ``path`` readable by its owner only (mode 0600)."""
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        os.fchmod(fd, 0o600)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_credentials(paths: AgentPaths, creds: DeviceCredentials) -> None:
    write_private(paths.device, json.dumps(creds.to_dict(), indent=2) + "\n")


def load_credentials(paths: AgentPaths) -> DeviceCredentials:
    """The stored credentials; ``NotPairedError`` when there are none."""
    try:
        values = json.loads(paths.device.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise NotPairedError() from None
    except (OSError, json.JSONDecodeError) as exc:
        raise AgentError(f"cannot read the pairing file {paths.device}: {exc}") from None
    try:
        keys = ("server_url", "token", "device_id", "patient_id")
        return DeviceCredentials(**{k: str(values[k]) for k in keys})
    except (KeyError, TypeError):
        raise AgentError(f"the pairing file {paths.device} is damaged; pair again") from None
