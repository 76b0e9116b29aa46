"""Open any recording by what the path is: a native ``.tgr`` file or a frame folder."""

from __future__ import annotations

from pathlib import Path

from telegait.recording.errors import MissingFileError, NotARecordingError
from telegait.recording.frames_folder import FolderRecording, is_frames_folder
from telegait.recording.native import NativeRecording, is_native_file

Recording = NativeRecording | FolderRecording


def open_recording(path: str | Path) -> Recording:
    """Open a recording for reading.

    Both readers share ``header``, ``n_frames``, ``timestamps_us``, ``read_frame(i)``,
    ``iter_frames(start, stop)`` and ``close()`` and are context managers.

    Parameters
    ----------
    path : path
        A native ``.tgr`` file or a ``kinect-v2-frames/1`` folder.

    Raises
    ------
    MissingFileError
        If nothing exists at ``path``.
    NotARecordingError
        If ``path`` is neither kind of recording.
    RecordingError
        Any other problem with the recording (see ``telegait.recording.errors``).
    """
    path = Path(path)
    if not path.exists():
        raise MissingFileError(f"{path} does not exist")
    if path.is_dir():
        if is_frames_folder(path):
            return FolderRecording(path)
        raise NotARecordingError(f"{path} is a folder without session.json")
    if is_native_file(path):
        return NativeRecording(path)
    raise NotARecordingError(
        f"{path} is neither a TeleGait .tgr recording nor a kinect-v2-frames/1 folder"
    )
