"""``import PATH``: a ``kinect-v2-frames/1`` folder or a ROS bag into a native recording."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from telegait.recording import RecordingError, import_frames_folder, import_rosbag
from telegait.recording.frames_folder import is_frames_folder


def import_path(src: str | Path, dest: Path, *, kind: str = "session",
                on_progress: Callable[[int, int], None] | None = None) -> Path:  # fmt: skip
    """Convert ``src`` to the native recording ``dest`` (which must not exist)."""
    src = Path(src)
    if not src.exists():
        raise RecordingError(f"{src} does not exist")
    if src.is_dir() and is_frames_folder(src):
        return import_frames_folder(src, dest, on_progress=on_progress)
    if src.suffix == ".bag" or (src.is_dir() and (src / "metadata.yaml").exists()):
        return import_rosbag(src, dest, kind=kind, on_progress=on_progress)  # type: ignore[arg-type]
    raise RecordingError(
        f"{src} is neither a kinect-v2-frames/1 folder (with session.json) nor a ROS bag "
        "(.bag file, or a ROS 2 bag folder with metadata.yaml)"
    )
