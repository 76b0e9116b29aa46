"""Tiny recordings for the server tests (small images keep uploads fast)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from telegait.recording import RecordingHeader, RecordingWriter, iter_parts
from telegait.recording.header import CameraParams

HEIGHT, WIDTH = 24, 32


def write_recording(path: Path, n_frames: int = 25, *, kind: str = "session", seed: int = 0,
                    frames_per_chunk: int = 10, patient: dict | None = None) -> Path:  # fmt: skip
    camera = CameraParams(width=WIDTH, height=HEIGHT, fx=30.0, fy=30.5, cx=15.2, cy=11.7)
    header = RecordingHeader(kind=kind, camera=camera, patient=patient or {})
    rng = np.random.default_rng(seed)
    with RecordingWriter(path, header, frames_per_chunk=frames_per_chunk, fsync=False) as w:
        for i in range(n_frames):
            ir = rng.poisson(800, (HEIGHT, WIDTH)).astype(np.uint16)
            depth_mm = (2500 + rng.normal(0, 3, (HEIGHT, WIDTH))).astype(np.uint16)
            w.write_frame(i * 33333, ir, depth_mm)
    return path


def parts_of(path: Path):
    return list(iter_parts(path))


def upload(client, token: str, path: Path, *, kind: str = "session", finish: bool = True):
    """Upload a recording part by part through the ingest API; returns the finish answer."""
    parts = parts_of(path)
    auth = {"Authorization": f"Bearer {token}"}
    r = client.post("/api/v1/ingest/recordings", headers=auth,
                    json={"recording_uid": parts[0].recording_id, "kind": kind})  # fmt: skip
    assert r.status_code in (200, 201), r.text
    for p in parts:
        r = client.put(
            f"/api/v1/ingest/recordings/{p.recording_id}/parts/{p.kind}/{p.index}",
            content=p.data,
            headers={**auth, "X-Content-SHA256": p.sha256,
                     "Content-Type": "application/octet-stream"},
        )  # fmt: skip
        assert r.status_code in (200, 201), r.text
    if not finish:
        return parts
    r = client.post(f"/api/v1/ingest/recordings/{parts[0].recording_id}/finish", headers=auth)
    assert r.status_code == 202, r.text
    return r.json()
