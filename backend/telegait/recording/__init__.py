"""Recordings: the native ``.tgr`` format, the ``kinect-v2-frames/1`` folder and ROS bags.

See ``docs/recording-format.md`` for the format and its guarantees.
"""

from telegait.recording.codec import DEFAULT_CODEC, Codec
from telegait.recording.errors import (
    ChecksumMismatchError,
    CorruptPartError,
    DecompressionBombError,
    FrameCountMismatchError,
    FrameShapeError,
    IncompleteRecordingError,
    InvalidHeaderError,
    MissingFileError,
    MissingIntrinsicsError,
    NotARecordingError,
    RecordingError,
    SizeLimitError,
    TimestampOrderError,
    TruncatedRecordingError,
    UnsupportedVersionError,
)
from telegait.recording.frames_folder import (
    FolderRecording,
    export_frames_folder,
    import_frames_folder,
)
from telegait.recording.header import Frame, Phase, RecordingHeader
from telegait.recording.native import (
    NativeRecording,
    assemble_parts,
    iter_parts,
    recover_recording,
)
from telegait.recording.parts import Part, parse_part
from telegait.recording.reader import Recording, open_recording
from telegait.recording.rosbag import import_rosbag
from telegait.recording.writer import RecordingWriter

__all__ = [
    "DEFAULT_CODEC",
    "ChecksumMismatchError",
    "Codec",
    "CorruptPartError",
    "DecompressionBombError",
    "FolderRecording",
    "Frame",
    "FrameCountMismatchError",
    "FrameShapeError",
    "IncompleteRecordingError",
    "InvalidHeaderError",
    "MissingFileError",
    "MissingIntrinsicsError",
    "NativeRecording",
    "NotARecordingError",
    "Part",
    "Phase",
    "Recording",
    "RecordingError",
    "RecordingHeader",
    "RecordingWriter",
    "SizeLimitError",
    "TimestampOrderError",
    "TruncatedRecordingError",
    "UnsupportedVersionError",
    "assemble_parts",
    "export_frames_folder",
    "import_frames_folder",
    "import_rosbag",
    "iter_parts",
    "open_recording",
    "parse_part",
    "recover_recording",
]
