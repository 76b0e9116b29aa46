"""Size and single-core speed of the native recording codecs against raw and 16-bit PNG.

Run: ``python bench/bench_recording.py`` (writes ``bench/results/recording.md``).
Frames are 150 walking frames of a simulated session (``telegait.simulate``, default
realism: sensor noise, flying pixels, saturated markers). Decode is measured end to end
through ``open_recording().iter_frames()``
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

from telegait.recording import Codec, RecordingWriter, open_recording
from telegait.simulate import SessionConfig, simulate_session

N_FRAMES = 150
H, W = 424, 512
RESULTS = Path(__file__).parent / "results" / "recording.md"


def load_frames():
    """150 consecutive walking frames of a simulated session (default realism)."""
    sim = simulate_session(SessionConfig(seed=1))
    walk = next(p for p in sim.header.phases if p.name == "walk")
    frames = [sim.render_frame(i) for i in range(walk.start_frame, walk.start_frame + N_FRAMES)]
    header = sim.header.model_copy(update={"phases": ()})
    source = f"telegait.simulate session seed 1, walking frames {walk.start_frame}-"
    source += f"{walk.start_frame + N_FRAMES - 1}"
    return source, header, [(f.timestamp_us, f.ir, f.depth_mm) for f in frames]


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
