"""Every way a recording can be wrong, as one exception family.

Each error names what is wrong and what to do; catching :class:`RecordingError` catches
them all. Readers never let a lower-level exception (``struct``, ``json``, blosc2, OpenCV,
rosbags) escape: they raise one of these instead.
"""

from __future__ import annotations


class RecordingError(Exception):
    """Base class of every error about a recording's content or layout."""


class NotARecordingError(RecordingError):
    """The path is neither a native ``.tgr`` file nor a ``kinect-v2-frames/1`` folder."""


class UnsupportedVersionError(RecordingError):
    """The file is a TeleGait recording of a format version this code cannot read."""


class TruncatedRecordingError(RecordingError):
    """A part ends before its declared length: the file or upload was cut short."""


class IncompleteRecordingError(TruncatedRecordingError):
    """The recording has no trailer: the recorder stopped before closing it, or a copy
    was cut short."""


class CorruptPartError(RecordingError):
    """A part's structure is inconsistent (bad tag, impossible field, wrong order)."""


class ChecksumMismatchError(CorruptPartError):
    """A part's bytes do not match the SHA-256 it carries or the trailer's index."""


class SizeLimitError(RecordingError):
    """A part, chunk or image is larger than the format allows."""


class DecompressionBombError(SizeLimitError):
    """A compressed plane declares a decoded size other than the frame size it must have."""


class InvalidHeaderError(RecordingError):
    """The recording's metadata (header, trailer or ``session.json``) is not valid."""


class MissingIntrinsicsError(InvalidHeaderError):
    """Camera intrinsics or distortion coefficients are missing."""


class FrameShapeError(RecordingError):
    """A frame has the wrong shape, dtype or bit depth."""


class TimestampOrderError(RecordingError):
    """Frame timestamps are not strictly increasing."""


class MissingFileError(RecordingError):
    """A file that a frame folder or ROS bag import needs is missing."""


class FrameCountMismatchError(RecordingError):
    """Two sources that must describe the same frames disagree on how many there are."""
