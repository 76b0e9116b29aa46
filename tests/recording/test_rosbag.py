import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from telegait.recording import (
    FrameCountMismatchError,
    FrameShapeError,
    MissingFileError,
    import_rosbag,
    open_recording,
)

from .conftest import make_frames

IR, DEPTH, INFO = "/kinect2/sd/image_ir", "/kinect2/sd/image_depth", "/kinect2/sd/camera_info"
K = [366.9, 0, 243.0, 0, 364.8, 207.7, 0, 0, 1]
D = [0.0966, -0.283, 1.59e-4, -5.08e-4, 0.105]
START_NS = 1_700_000_000 * 10**9 + 123_456_789


def _messages(store, frames, encoding="16UC1", skip_depth=()):
    ts = get_typestore(store)
    t = ts.types
    ros1 = store == Stores.ROS1_NOETIC

    def header(stamp_ns):
        time = t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        extra = {"seq": 0} if ros1 else {}
        return t["std_msgs/msg/Header"](stamp=time, frame_id="kinect2_ir_optical_frame", **extra)

    def image(stamp_ns, a):
        return t["sensor_msgs/msg/Image"](
            header=header(stamp_ns), height=a.shape[0], width=a.shape[1], encoding=encoding,
            is_bigendian=0, step=a.shape[1] * 2, data=a.astype("<u2").view(np.uint8).ravel(),
        )  # fmt: skip

    h, w = frames[0][1].shape
    roi = t["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    names = ("D", "K", "R", "P") if ros1 else ("d", "k", "r", "p")
    matrices = dict(
        zip(names, (np.array(D), np.array(K, float), np.eye(3).ravel(), np.zeros(12)), strict=True)
    )
    info = t["sensor_msgs/msg/CameraInfo"](
        header=header(START_NS), height=h, width=w, distortion_model="plumb_bob",
        binning_x=0, binning_y=0, roi=roi, **matrices,
    )  # fmt: skip
    out = [(INFO, "sensor_msgs/msg/CameraInfo", info, START_NS)]
    for i, (t_us, ir, depth_mm) in enumerate(frames):
        stamp = START_NS + t_us * 1000
        out.append((IR, "sensor_msgs/msg/Image", image(stamp, ir), stamp))
        if i not in skip_depth:
            out.append((DEPTH, "sensor_msgs/msg/Image", image(stamp, depth_mm), stamp + 1000))
    return ts, out


def write_bag(path, store, frames, **kwargs):
    ts, messages = _messages(store, frames, **kwargs)
    ros1 = store == Stores.ROS1_NOETIC
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    with writer:
        conns = {}
        for topic, msgtype, msg, stamp in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_ros1(msg, msgtype) if ros1 else ts.serialize_cdr(msg, msgtype)
            writer.write(conns[topic], stamp, data)
    return path


@pytest.mark.parametrize(
    ("store", "name"), [(Stores.ROS1_NOETIC, "k.bag"), (Stores.ROS2_HUMBLE, "k_ros2")]
)
def test_kinect2_bridge_bag_imports_exactly(tmp_path, store, name):
    frames = make_frames(6, height=424, width=512)
    bag = write_bag(tmp_path / name, store, frames)
    dest = import_rosbag(bag, tmp_path / "r.tgr", serial="299150235147")
    with open_recording(dest) as rec:
        camera = rec.header.camera
        assert (camera.fx, camera.fy, camera.cx, camera.cy) == (366.9, 364.8, 243.0, 207.7)
        assert (camera.k1, camera.k2, camera.p1, camera.p2, camera.k3) == tuple(D)
        assert rec.header.device.serial == "299150235147"
        np.testing.assert_array_equal(rec.timestamps_us, [f[0] for f in frames])
        for frame, (_, ir, depth_mm) in zip(rec.iter_frames(), frames, strict=True):
            np.testing.assert_array_equal(frame.ir, ir)
            np.testing.assert_array_equal(frame.depth_mm, depth_mm)


def test_unpaired_messages_raise_unless_dropped(tmp_path):
    frames = make_frames(5, height=424, width=512)
    bag = write_bag(tmp_path / "k.bag", Stores.ROS1_NOETIC, frames, skip_depth={2})
    with pytest.raises(FrameCountMismatchError, match="partner"):
        import_rosbag(bag, tmp_path / "r.tgr")
    assert not (tmp_path / "r.tgr").exists()
    import_rosbag(bag, tmp_path / "r.tgr", drop_unpaired=True)
    with open_recording(tmp_path / "r.tgr") as rec:
        assert rec.n_frames == 4


def test_8_bit_images_and_missing_topics_are_clear_errors(tmp_path):
    frames = make_frames(2, height=424, width=512)
    bag = write_bag(tmp_path / "k.bag", Stores.ROS1_NOETIC, frames, encoding="mono8")
    with pytest.raises(FrameShapeError, match="16-bit"):
        import_rosbag(bag, tmp_path / "r.tgr")
    good = write_bag(tmp_path / "g.bag", Stores.ROS1_NOETIC, frames)
    with pytest.raises(MissingFileError, match="/kinect2/qhd/image_depth"):
        import_rosbag(good, tmp_path / "r.tgr", depth_topic="/kinect2/qhd/image_depth")
    with pytest.raises(MissingFileError):
        import_rosbag(tmp_path / "none.bag", tmp_path / "r.tgr")
