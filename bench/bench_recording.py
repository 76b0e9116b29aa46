"""Size and single-core speed of the native recording codecs against raw and 16-bit PNG.

Run: ``python bench/bench_recording.py`` (writes ``bench/results/recording.md``).
Frames come from ``telegait.simulate`` when it imports, else from the synthetic scene
below (floor, wall and a walking body at 1-4.5 m, depth noise 1.5-5 mm growing with
distance, zeros at the edges and under markers; IR 1e2-1e4 with shot noise and saturated
marker blobs). Decode is measured end to end through ``open_recording().iter_frames()``
(checksums included), pinned to one core.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from telegait.mocap.camera import CameraModel
from telegait.recording import Codec, RecordingHeader, RecordingWriter, open_recording
from telegait.recording.header import CameraParams

N_FRAMES = 150
H, W = 424, 512
RESULTS = Path(__file__).parent / "results" / "recording.md"


def synthetic_frames(n_frames: int, rng: np.random.Generator):
    """(timestamp_us, ir, depth_mm) of a person walking across a room."""
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    floor_mm = 1300 + 3200 * np.clip((H - r) / (H * 0.55), 0, 1) ** 1.6
    base_mm = np.where(r > H * 0.45, np.minimum(floor_mm, 4400.0), 4400.0)
    reflectivity = 0.6 + 0.4 * np.cos(c / 70.0) * np.cos(r / 55.0)
    for i in range(n_frames):
        depth = base_mm.copy()
        centre = 60 + (i * 3) % (W - 120)
        body = (np.abs(c - centre) < 35 + 10 * np.sin(r / 40.0)) & (r > 50) & (r < 390)
        depth[body] = 2600 + 40 * np.cos((c[body] - centre) / 25.0)
        sigma_mm = 1.5 + 3.5 * (depth - 1000) / 3500
        depth_mm = depth + rng.normal(0.0, 1.0, depth.shape) * sigma_mm
        ir_mean = np.clip(4e9 / depth**2 * reflectivity, 100, 10000)
        ir = rng.poisson(ir_mean).astype(np.float64)
        edge = (c < 4) | (c > W - 5) | (rng.random(depth.shape) < 0.005)
        depth_mm[edge] = 0
        for _ in range(12):
            mc, mr = centre + rng.integers(-30, 31), rng.integers(70, 380)
            blob = (c - mc) ** 2 + (r - mr) ** 2 < 6
            ir[blob], depth_mm[blob] = 65535, 0
        yield (
            i * 33333,
            np.clip(ir, 0, 65535).astype(np.uint16),
            np.clip(depth_mm, 0, 65535).astype(np.uint16),
        )


def load_frames():
    try:
        from telegait.simulate import SessionConfig, simulate_session
    except ImportError:
        rng = np.random.default_rng(7)
        header = RecordingHeader(camera=CameraParams.from_model(CameraModel.kinect_v2_default()))
        return (
            "synthetic scene (telegait.simulate not available)",
            header,
            list(synthetic_frames(N_FRAMES, rng)),
        )
    sim = simulate_session(SessionConfig(seed=1))
    frames = []
    for frame in sim.frames():
        frames.append((frame.timestamp_us, frame.ir, frame.depth_mm))
        if len(frames) == N_FRAMES:
            break
    return "telegait.simulate session, seed 1", sim.header, frames


def bench_native(tmp: Path, header, frames, codec: Codec) -> dict:
    path = tmp / f"{codec.name}.tgr"
    start = time.perf_counter()
    with RecordingWriter(path, header, codec=codec, fsync=False) as writer:
        for frame in frames:
            writer.write_frame(*frame)
    encode_s = time.perf_counter() - start
    best_decode_s = np.inf
    for _ in range(3):
        start = time.perf_counter()
        with open_recording(path) as rec:
            for _ in rec.iter_frames():
                pass
        best_decode_s = min(best_decode_s, time.perf_counter() - start)
    with open_recording(path) as rec:
        assert all(
            np.array_equal(f.ir, frames[f.index][1])
            and np.array_equal(f.depth_mm, frames[f.index][2])
            for f in rec.iter_frames()
        ), "not lossless"
    return {"bytes": path.stat().st_size, "encode_s": encode_s, "decode_s": best_decode_s}


def bench_png(frames) -> dict:
    start = time.perf_counter()
    blobs = [cv2.imencode(".png", plane)[1] for _, ir, depth in frames for plane in (ir, depth)]
    encode_s = time.perf_counter() - start
    start = time.perf_counter()
    for blob in blobs:
        cv2.imdecode(blob, cv2.IMREAD_UNCHANGED)
    decode_s = time.perf_counter() - start
    return {"bytes": sum(b.size for b in blobs), "encode_s": encode_s, "decode_s": decode_s}


def machine() -> str:
    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if "model name" in line),
        platform.processor(),
    )
    uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    return f"`{uname}`; CPU {cpu}; {os.cpu_count()} cores (benchmark pinned to 1)"


def main() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    cv2.setNumThreads(1)
    source, header, frames = load_frames()
    raw_bytes = len(frames) * H * W * 2 * 2
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for codec in Codec:
            rows[f"native, codec {int(codec)} {codec.name}"] = bench_native(
                Path(tmp), header, frames, codec
            )
    rows["16-bit PNG (cv2, default level)"] = bench_png(frames)
    n = len(frames)
    lines = [
        "# Native recording codecs: size and single-core speed",
        "",
        f"- date: {datetime.datetime.now().isoformat(timespec='seconds')}",
        f"- machine: {machine()}",
        f"- frames: {n} IR+depth pairs of {W}x{H} uint16 from {source}",
        "- command: `python bench/bench_recording.py`",
        "- targets: size <= 60% of raw; decode >= 1000 pairs/s on one core",
        "",
        "| format | size / raw | encode pairs/s | decode pairs/s |",
        "|---|---|---|---|",
    ]
    for name, row in rows.items():
        lines.append(
            f"| {name} | {row['bytes'] / raw_bytes:.3f} | {n / row['encode_s']:.0f} | "
            f"{n / row['decode_s']:.0f} |"
        )
    lines.append("")
    lines.append(
        "Native rows include the container (headers, checksums, trailer) and decode through "
        "`open_recording().iter_frames()` with every chunk's SHA-256 verified; best of 3 decodes."
    )
    RESULTS.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
