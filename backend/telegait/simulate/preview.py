"""PNG previews of simulated frames for inspection (I/O at the edge)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from telegait.recording.header import Frame


class _Renders(Protocol):
    n_frames: int

    def render_frame(self, i: int) -> Frame: ...


def ir_display(ir: NDArray[np.uint16], mode: str = "log") -> NDArray[np.uint8]:
    """IR to 8 bit: ``"log"`` (log1p over the full range) or ``"viewer"`` (x0.02 and
    clip, as kinect2_viewer shows it: 12750 and above is white)."""
    x = ir.astype(np.float64)
    if mode == "viewer":
        return np.clip(x * 0.02, 0, 255).astype(np.uint8)
    if mode != "log":
        raise ValueError(f"mode must be 'log' or 'viewer', got {mode!r}")
    return np.clip(255 * np.log1p(x) / np.log1p(65535.0), 0, 255).astype(np.uint8)


def depth_display(
    depth_mm: NDArray[np.uint16], near_mm: float = 500.0, far_mm: float = 4500.0
) -> NDArray[np.uint8]:
    """Depth to a BGR colour map (TURBO, near = red); 0 (no reading) is black."""
    d = depth_mm.astype(np.float64)
    scaled = np.clip((far_mm - d) / (far_mm - near_mm), 0, 1)
    colour = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
    colour[depth_mm == 0] = 0
    return colour


def preview(sim: _Renders, out_dir: str | Path, frames: Sequence[int]) -> list[Path]:
    """Write ``ir_<i>.png`` (log), ``ir_viewer_<i>.png`` (x0.02) and ``depth_<i>.png``.

    Returns the written paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for i in frames:
        f = sim.render_frame(int(i))
        for name, img in (
            (f"ir_{i:05d}.png", ir_display(f.ir, "log")),
            (f"ir_viewer_{i:05d}.png", ir_display(f.ir, "viewer")),
            (f"depth_{i:05d}.png", depth_display(f.depth_mm)),
        ):
            path = out / name
            cv2.imwrite(str(path), img)
            written.append(path)
    return written
