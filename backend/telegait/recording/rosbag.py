"""Import ROS 1 and ROS 2 bags recorded from ``kinect2_bridge`` (iai_kinect2).

Reads the ``sd`` (512x424) IR and depth image topics (``16UC1``) and ``camera_info``
with the ``rosbags`` library, no ROS installation needed. IR and depth messages are
paired by identical header stamps; timestamps are the stamps relative to the first pair.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from telegait.recording.errors import (
    FrameCountMismatchError,
    FrameShapeError,
    InvalidHeaderError,
    MissingFileError,
    MissingIntrinsicsError,
    RecordingError,
)
from telegait.recording.header import CameraParams, Device, RecordingHeader, RecordingKind
from telegait.recording.writer import RecordingWriter

DEFAULT_IR_TOPIC = "/kinect2/sd/image_ir"
DEFAULT_DEPTH_TOPIC = "/kinect2/sd/image_depth"
DEFAULT_INFO_TOPIC = "/kinect2/sd/camera_info"
_16BIT_ENCODINGS = ("16UC1", "mono16")


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _image(msg: Any, topic: str) -> NDArray[np.uint16]:
    if msg.encoding not in _16BIT_ENCODINGS:
        raise FrameShapeError(
            f"{topic}: image encoding {msg.encoding!r}, expected 16-bit single-channel "
            f"{_16BIT_ENCODINGS[0]} (use kinect2_bridge's sd topics)"
        )
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if step < 2 * width or data.size != step * height:
        raise FrameShapeError(
            f"{topic}: {data.size} data bytes do not form {height} rows of step {step} "
            f"for width {width}"
        )
    rows = data.reshape(height, step)[:, : 2 * width]
    dtype = ">u2" if msg.is_bigendian else "<u2"
    return np.ascontiguousarray(rows).view(dtype).astype(np.uint16)


def _camera(msg: Any, topic: str) -> CameraParams:
    k = np.asarray(getattr(msg, "K", getattr(msg, "k", ())), dtype=np.float64)
    d = np.asarray(getattr(msg, "D", getattr(msg, "d", ())), dtype=np.float64)
    if k.size != 9 or k[0] == 0 or k[4] == 0:
        raise MissingIntrinsicsError(f"{topic}: camera_info has no intrinsic matrix K")
    if d.size < 5 or np.any(d[5:] != 0):
        raise MissingIntrinsicsError(
            f"{topic}: distortion {msg.distortion_model!r} with {d.size} terms; expected "
            "plumb_bob [k1, k2, p1, p2, k3]"
        )
    k1, k2, p1, p2, k3 = d[:5].tolist()
    try:
        return CameraParams(
            width=int(msg.width), height=int(msg.height), fx=float(k[0]), fy=float(k[4]),
            cx=float(k[2]), cy=float(k[5]), k1=k1, k2=k2, k3=k3, p1=p1, p2=p2,
        )  # fmt: skip
    except ValueError as exc:
        raise InvalidHeaderError(f"{topic}: camera_info is not a valid camera: {exc}") from None


def import_rosbag(
    src: str | Path,
    dest: str | Path,
    *,
    ir_topic: str = DEFAULT_IR_TOPIC,
    depth_topic: str = DEFAULT_DEPTH_TOPIC,
    info_topic: str = DEFAULT_INFO_TOPIC,
    kind: RecordingKind = "session",
    serial: str = "unknown",
    drop_unpaired: bool = False,
    on_progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Convert a ``kinect2_bridge`` bag (ROS 1 ``.bag`` file or ROS 2 bag folder) to ``.tgr``.

    Parameters
    ----------
    src : path
        ROS 1 ``.bag`` file or ROS 2 bag directory.
    dest : path
        Native recording to create.
    ir_topic, depth_topic, info_topic : str
        ``sensor_msgs/Image`` (16UC1) topics and the ``sensor_msgs/CameraInfo`` topic.
    kind : {"session", "calibration"}
    serial : str
        The device serial, which the bag does not record.
    drop_unpaired : bool
        Skip IR or depth messages without a partner of the same stamp instead of raising.
    on_progress : callable(done, total), optional
        Called per message read.

    Returns
    -------
    Path
        ``dest``.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    src, dest = Path(src), Path(dest)
    if not src.exists():
        raise MissingFileError(f"{src} does not exist")
    try:
        reader = AnyReader([src], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises its own reader errors for bad bags
        raise RecordingError(f"{src} is not a readable ROS bag ({exc})") from None
    try:
        topics = {c.topic for c in reader.connections}
        absent = [t for t in (ir_topic, depth_topic, info_topic) if t not in topics]
        if absent:
            raise MissingFileError(f"{src} has no topics {absent}; it has {sorted(topics)}")
        info_conns = [c for c in reader.connections if c.topic == info_topic]
        info = next(
            (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(info_conns)), None
        )
        if info is None:
            raise MissingIntrinsicsError(f"{src}: {info_topic} has no message")
        camera = _camera(info, info_topic)
        image_conns = [c for c in reader.connections if c.topic in (ir_topic, depth_topic)]
        total = sum(c.msgcount for c in image_conns)
        header = RecordingHeader(kind=kind, device=Device(serial=serial), camera=camera)
        shape = (camera.height, camera.width)
        waiting: dict[str, dict[int, NDArray[np.uint16]]] = {ir_topic: {}, depth_topic: {}}
        with RecordingWriter(dest, header, fsync=False) as writer:
            first_ns: int | None = None
            for done, (conn, _, raw) in enumerate(reader.messages(image_conns), start=1):
                msg = reader.deserialize(raw, conn.msgtype)
                image = _image(msg, conn.topic)
                if image.shape != shape:
                    raise FrameShapeError(
                        f"{conn.topic}: image is {image.shape}, camera_info says {shape}"
                    )
                stamp = _stamp_ns(msg)
                other = depth_topic if conn.topic == ir_topic else ir_topic
                partner = waiting[other].pop(stamp, None)
                if partner is None:
                    waiting[conn.topic][stamp] = image
                else:
                    ir, depth_mm = (image, partner) if conn.topic == ir_topic else (partner, image)
                    first_ns = stamp if first_ns is None else first_ns
                    writer.write_frame((stamp - first_ns) // 1000, ir, depth_mm)
                if on_progress is not None:
                    on_progress(done, total)
            unpaired = {t: len(v) for t, v in waiting.items()}
            if any(unpaired.values()) and not drop_unpaired:
                raise FrameCountMismatchError(
                    f"{src}: messages without a partner of the same stamp: {unpaired}; pass "
                    "drop_unpaired=True to skip them"
                )
    except BaseException:
        dest.unlink(missing_ok=True)
        raise
    finally:
        reader.close()
    return dest
