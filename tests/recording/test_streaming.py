import tracemalloc

from telegait.recording import open_recording
from telegait.recording.header import CameraParams

from .conftest import make_frames, small_header, write_recording


def test_iterating_holds_about_one_chunk_whatever_the_length(tmp_path):
    frames_per_chunk, n_chunks, h, w = 4, 60, 64, 96
    frames = make_frames(frames_per_chunk * n_chunks, height=h, width=w)
    camera = CameraParams(width=w, height=h, fx=90.0, fy=90.0, cx=47.5, cy=31.5)
    path = tmp_path / "long.tgr"
    write_recording(path, frames, small_header(camera=camera), frames_per_chunk=frames_per_chunk)
    del frames
    chunk_raw_bytes = frames_per_chunk * h * w * 2 * 2
    with open_recording(path) as rec:
        tracemalloc.start()
        n_read = 0
        for frame in rec.iter_frames():
            n_read += int(frame.depth_mm.shape == (h, w))
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert n_read == frames_per_chunk * n_chunks
    assert path.stat().st_size > 20 * chunk_raw_bytes
    assert peak < 3 * chunk_raw_bytes, (peak, chunk_raw_bytes)
