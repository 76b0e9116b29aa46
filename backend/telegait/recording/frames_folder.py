"""The ``kinect-v2-frames/1`` interchange folder: read it, import it, export to it.

Layout (``docs/recording-format.md``): ``session.json``, ``frames.csv`` with header
``frame,timestamp_us``, and 16-bit single-channel PNGs ``ir/000000.png`` and
``depth/000000.png`` (depth in mm, 0 = no reading). With ``"orientation": "mirrored"``
the images are libfreenect2-style: the reader flips them and the camera with
:func:`telegait.mocap.camera.mirrored`, so every frame it yields is un-mirrored.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import CameraParameterError, mirrored
from telegait.recording.errors import (
    CorruptPartError,
    FrameCountMismatchError,
    FrameShapeError,
    InvalidHeaderError,
    MissingFileError,
    MissingIntrinsicsError,
    RecordingError,
)
from telegait.recording.header import CameraParams, Frame, RecordingHeader
from telegait.recording.parts import check_timestamps, validate_header

FOLDER_FORMAT = "kinect-v2-frames/1"
_CAMERA_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2")
_REQUIRED_KEYS = {"format", "kind", "camera", "fps"}
_OPTIONAL_KEYS = {"device", "phases", "subject", "orientation", "patient"}
_CSV_HEADER = ["frame", "timestamp_us"]
_PNG_WRITE_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 1]

ProgressCallback = Callable[[int, int], None]


def frame_png_name(index: int) -> str:
    """File name of frame ``index`` in ``ir/`` and ``depth/``: ``000042.png``."""
    return f"{index:06d}.png"


def is_frames_folder(path: str | Path) -> bool:
    """Whether ``path`` is a directory holding a ``session.json``."""
    return (Path(path) / "session.json").is_file()


def _header_from_session(doc: Any, where: str) -> tuple[RecordingHeader, bool]:
    """The recording header (un-mirrored) and whether the folder's images are mirrored."""
    if not isinstance(doc, dict):
        raise InvalidHeaderError(f"{where} must hold a JSON object")
    if doc.get("format") != FOLDER_FORMAT:
        raise InvalidHeaderError(
            f"{where}: format is {doc.get('format')!r}, expected {FOLDER_FORMAT!r}"
        )
    unknown = set(doc) - _REQUIRED_KEYS - _OPTIONAL_KEYS
    if unknown:
        raise InvalidHeaderError(f"{where}: unknown keys {sorted(unknown)}")
    missing = _REQUIRED_KEYS - set(doc)
    if "camera" in missing:
        raise MissingIntrinsicsError(
            f"{where} has no 'camera': add the intrinsics {list(_CAMERA_KEYS)}"
        )
    if missing:
        raise InvalidHeaderError(f"{where} lacks {sorted(missing)}")
    camera = doc["camera"]
    if not isinstance(camera, dict):
        raise InvalidHeaderError(f"{where}: 'camera' must be an object")
    missing_camera = [k for k in _CAMERA_KEYS if k not in camera]
    if missing_camera:
        raise MissingIntrinsicsError(
            f"{where}: camera lacks {missing_camera}; all of {list(_CAMERA_KEYS)} are required "
            "(use 0 for distortion terms the device does not report)"
        )
    orientation = doc.get("orientation", "bridge")
    if orientation not in ("bridge", "mirrored"):
        raise InvalidHeaderError(
            f"{where}: orientation {orientation!r} is not 'bridge' or 'mirrored'"
        )
    values = {k: v for k, v in doc.items() if k not in ("format", "orientation")}
    header = validate_header(values, where)
    if orientation == "mirrored":
        try:
            flipped = mirrored(header.camera_model())
        except CameraParameterError as exc:
            raise InvalidHeaderError(f"{where}: mirrored camera is invalid: {exc}") from None
        header = header.model_copy(update={"camera": CameraParams.from_model(flipped)})
    return header, orientation == "mirrored"


def _session_from_header(header: RecordingHeader) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "format": FOLDER_FORMAT,
        "kind": header.kind,
        "device": header.device.model_dump(),
        "camera": header.camera.model_dump(),
        "fps": header.fps,
    }
    if header.phases:
        doc["phases"] = [p.model_dump() for p in header.phases]
    if header.subject is not None:
        doc["subject"] = header.subject.model_dump()
    if header.patient:
        doc["patient"] = header.patient
    return doc


def _read_timestamps(path: Path) -> NDArray[np.int64]:
    if not path.is_file():
        raise MissingFileError(f"{path} is missing: a frame folder lists its frames there")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InvalidHeaderError(f"{path} is not a readable CSV file ({exc})") from None
    if not rows or rows[0] != _CSV_HEADER:
        raise InvalidHeaderError(f"{path} must start with the header line 'frame,timestamp_us'")
    stamps = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            frame, stamp = (int(v) for v in row)
        except ValueError:
            raise InvalidHeaderError(
                f"{path} line {line}: expected two integers 'frame,timestamp_us', got {row}"
            ) from None
        if frame != line - 2:
            raise FrameCountMismatchError(
                f"{path} line {line}: frame {frame}, expected {line - 2} (frames are numbered "
                "from 0 without gaps)"
            )
        stamps.append(stamp)
    timestamps_us = np.asarray(stamps, dtype=np.int64)
    check_timestamps(timestamps_us, -1, str(path))
    return timestamps_us


def _check_png_files(folder: Path, n_frames: int) -> None:
    expected = {frame_png_name(i) for i in range(n_frames)}
    for plane in ("ir", "depth"):
        directory = folder / plane
        found = {p.name for p in directory.glob("*.png")} if directory.is_dir() else set()
        missing = sorted(expected - found)
        if missing:
            raise MissingFileError(
                f"{directory}: {len(missing)} of the {n_frames} frames in frames.csv have no "
                f"PNG, first {missing[:3]}"
            )
        extra = sorted(found - expected)
        if extra:
            raise FrameCountMismatchError(
                f"{directory} holds {len(found)} PNGs but frames.csv lists {n_frames} frames "
                f"(extra: {extra[:3]})"
            )


class FolderRecording:
    """A ``kinect-v2-frames/1`` folder opened for reading, with the native reader's API.

    Attributes
    ----------
    header : RecordingHeader
        Un-mirrored (``orientation`` "bridge") whatever the folder's orientation.
    mirrored : bool
        Whether the folder's images are mirrored (they are flipped on reading).
    n_frames : int
    timestamps_us : ndarray of shape (n_frames,), int64
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        session_path = self.path / "session.json"
        if not session_path.is_file():
            raise MissingFileError(f"{session_path} is missing: not a {FOLDER_FORMAT} folder")
        try:
            doc = json.loads(session_path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InvalidHeaderError(f"{session_path} is not valid JSON ({exc})") from None
        self.header, self.mirrored = _header_from_session(doc, str(session_path))
        self._timestamps_us = _read_timestamps(self.path / "frames.csv")
        late = [p.name for p in self.header.phases if p.end_frame >= self.n_frames]
        if late:
            raise FrameCountMismatchError(
                f"{session_path}: phases {late} end after the last frame in frames.csv "
                f"({self.n_frames - 1})"
            )
        _check_png_files(self.path, self.n_frames)

    @property
    def n_frames(self) -> int:
        return len(self._timestamps_us)

    @property
    def timestamps_us(self) -> NDArray[np.int64]:
        return self._timestamps_us.copy()

    def _read_png(self, plane: str, index: int) -> NDArray[np.uint16]:
        path = self.path / plane / frame_png_name(index)
        data = np.fromfile(path, dtype=np.uint8) if path.is_file() else None
        if data is None:
            raise MissingFileError(f"{path} is missing")
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
        if image is None:
            raise CorruptPartError(f"{path} is not a readable PNG image")
        if image.dtype != np.uint16:
            raise FrameShapeError(
                f"{path} has {image.dtype} pixels: {plane} PNGs must be 16-bit single-channel"
            )
        shape = (self.header.camera.height, self.header.camera.width)
        if image.shape != shape:
            raise FrameShapeError(
                f"{path} has shape {image.shape}, session.json says {shape} "
                "(16-bit single-channel images of the camera's size)"
            )
        if self.mirrored:
            image = image[:, ::-1]
        return np.ascontiguousarray(image, dtype=np.uint16)

    def read_frame(self, index: int) -> Frame:
        """Read frame ``index`` (0 <= index < n_frames)."""
        if not 0 <= index < self.n_frames:
            raise IndexError(f"frame {index} is outside 0..{self.n_frames - 1}")
        ir = self._read_png("ir", index)
        depth_mm = self._read_png("depth", index)
        return Frame(index, int(self._timestamps_us[index]), ir, depth_mm)

    def iter_frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Yield frames ``start`` to ``stop - 1`` in order, one at a time."""
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        for index in range(max(start, 0), stop):
            yield self.read_frame(index)

    def close(self) -> None:
        """Nothing is held open; present for the common reader API."""

    def __enter__(self) -> FolderRecording:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _write_png(path: Path, image: NDArray[np.uint16]) -> None:
    ok, data = cv2.imencode(".png", image, _PNG_WRITE_PARAMS)
    if not ok:
        raise RecordingError(f"OpenCV could not encode {path}")
    data.tofile(path)


def export_frames_folder(
    src: str | Path, dest: str | Path, *, on_progress: ProgressCallback | None = None
) -> Path:
    """Write any recording as a ``kinect-v2-frames/1`` folder (un-mirrored).

    Parameters
    ----------
    src : path
        A native file or a frame folder (see :func:`telegait.recording.open_recording`).
    dest : path
        A folder that does not exist yet or is empty.
    on_progress : callable(done, total), optional

    Returns
    -------
    Path
        ``dest``.
    """
    from telegait.recording.reader import open_recording

    dest = Path(dest)
    if dest.exists() and (not dest.is_dir() or any(dest.iterdir())):
        raise FileExistsError(f"{dest} exists and is not an empty folder")
    with open_recording(src) as recording:
        for plane in ("ir", "depth"):
            (dest / plane).mkdir(parents=True, exist_ok=True)
        session = _session_from_header(recording.header)
        (dest / "session.json").write_text(json.dumps(session, indent=2) + "\n", encoding="utf-8")
        with open(dest / "frames.csv", "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(_CSV_HEADER)
            writer.writerows(enumerate(recording.timestamps_us.tolist()))
        for frame in recording.iter_frames():
            _write_png(dest / "ir" / frame_png_name(frame.index), frame.ir)
            _write_png(dest / "depth" / frame_png_name(frame.index), frame.depth_mm)
            if on_progress is not None:
                on_progress(frame.index + 1, recording.n_frames)
    return dest


def import_frames_folder(
    src: str | Path, dest: str | Path, *, on_progress: ProgressCallback | None = None
) -> Path:
    """Convert a ``kinect-v2-frames/1`` folder to a native recording, exactly.

    Mirrored folders are flipped to the un-mirrored convention on the way.

    Returns
    -------
    Path
        ``dest``.
    """
    from telegait.recording.writer import RecordingWriter

    with FolderRecording(src) as folder:
        header = folder.header.model_copy(update={"phases": ()})
        with RecordingWriter(dest, header, fsync=False) as writer:
            for frame in folder.iter_frames():
                writer.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
                if on_progress is not None:
                    on_progress(frame.index + 1, folder.n_frames)
            for phase in folder.header.phases:
                writer.mark_phase(phase.name, phase.start_frame, phase.end_frame)
    return Path(dest)
