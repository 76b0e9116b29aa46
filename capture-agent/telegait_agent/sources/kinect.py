"""The Kinect v2 through libfreenect2 (``pylibfreenect2``, the optional extra ``kinect``).

Only the IR and depth streams are opened (``FrameType.Ir | FrameType.Depth``): the colour
camera is never started, so no colour image exists to be recorded. libfreenect2 delivers
mirrored float32 images; they are flipped to the un-mirrored convention, clipped to uint16
and the device's IR intrinsics converted with :func:`telegait.mocap.camera.mirrored`.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np

from telegait.recording import Frame
from telegait.recording.header import CameraParams, Device
from telegait_agent.errors import SourceUnavailableError
from telegait_agent.sources.base import FrameSource

INSTALL_HINT = (
    "The Kinect support is not installed on this computer. Ask your clinic, or install it "
    "with: pip install 'telegait-agent[kinect]' (it needs libfreenect2)."
)
NO_DEVICE = (
    "No Kinect camera was found. Check that it is plugged into a USB 3 port and that its "
    "power adapter is connected, then try again."
)


def _import_freenect():
    try:
        import pylibfreenect2
    except (ImportError, OSError) as exc:  # OSError: the shared library itself is missing
        raise SourceUnavailableError(f"{INSTALL_HINT} ({exc})") from None
    return pylibfreenect2


def to_bridge(image: np.ndarray) -> np.ndarray:
    """A libfreenect2 float32 image (mirrored) as un-mirrored uint16."""
    return np.ascontiguousarray(np.clip(np.asarray(image)[:, ::-1], 0, 65535).astype(np.uint16))


class KinectSource(FrameSource):
    label = "Kinect v2"

    def __init__(self, *, timeout_ms: int = 2000) -> None:
        fn = _import_freenect()
        self._fn = fn
        self._freenect = fn.Freenect2()
        if self._freenect.enumerateDevices() == 0:
            raise SourceUnavailableError(NO_DEVICE)
        self._serial = self._freenect.getDeviceSerialNumber(0)
        self._device = self._freenect.openDevice(self._serial, pipeline=fn.CpuPacketPipeline())
        self._listener = fn.SyncMultiFrameListener(fn.FrameType.Ir | fn.FrameType.Depth)
        self._device.setIrAndDepthFrameListener(self._listener)
        self._device.startStreams(rgb=False, depth=True)
        self._timeout_ms = timeout_ms
        ir = self._device.getIrCameraParams()
        from telegait.mocap.camera import CameraModel, mirrored

        raw = CameraModel.from_dict({"width": 512, "height": 424, "fx": ir.fx, "fy": ir.fy,
                                     "cx": ir.cx, "cy": ir.cy, "k1": ir.k1, "k2": ir.k2,
                                     "k3": ir.k3, "p1": ir.p1, "p2": ir.p2})  # fmt: skip
        self._camera = CameraParams.from_model(mirrored(raw))

    @property
    def camera(self) -> CameraParams:
        return self._camera

    @property
    def device(self) -> Device:
        return Device(model="Kinect v2", serial=str(self._serial)[:64])

    def frames(self) -> Iterator[Frame]:
        fn = self._fn
        start = None
        index = 0
        while True:
            frames = fn.FrameMap()
            if not self._listener.waitForNewFrame(frames, self._timeout_ms):
                raise SourceUnavailableError(
                    "The Kinect stopped sending images. Check its cables and try again."
                )
            try:
                ir = to_bridge(frames["ir"].asarray(np.float32))
                depth = to_bridge(frames["depth"].asarray(np.float32))
            finally:
                self._listener.release(frames)
            now = time.monotonic_ns() // 1000
            start = now if start is None else start
            yield Frame(index, now - start, ir, depth)
            index += 1

    def close(self) -> None:
        self._device.stop()
        self._device.close()
