"""A simulated scene-calibration recording for Alg. 4 (Ye et al. 2016, Sec. IV-A).

The empty room, then four floor markers placed one at a time at the corners of a
rectangle centred on the walking line: during each placement a forearm and hand (one
capsule) reaches down to the floor spot and back up (motion that frame subtraction
sees), the marker appearing when the hand touches the floor; then the scene is still.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import cached_property

import numpy as np

from telegait.mocap.camera import project_points
from telegait.recording.header import CameraParams, Frame, Phase, RecordingHeader
from telegait.simulate.config import SIMULATED_DEVICE, CalibrationConfig, RealismConfig
from telegait.simulate.raster import Instant, sphere_coverage
from telegait.simulate.render import FrameRenderer, exposure_offsets_s
from telegait.simulate.scene import Scene
from telegait.simulate.session import interferer_xyz_mm
from telegait.simulate.truth import CalibrationTruth

N_MARKERS = 4
_ARM_RADIUS_MM = 40.0
_ARM_LENGTH_MM = 650.0
_HAND_TOP_MM = 1300.0  # height of the hand tip above the floor at the start and end
_EXPOSURE_S = 0.012


class SimulatedCalibration:
    """A calibration recording of :class:`CalibrationConfig`; frames render on demand."""

    def __init__(self, config: CalibrationConfig) -> None:
        self.config = config
        self.scene = Scene(config.scene)
        c = config
        self.place_start_s = c.empty_s + np.arange(N_MARKERS) * (c.placing_s + c.still_s)
        duration = c.empty_s + N_MARKERS * (c.placing_s + c.still_s)
        self.n_frames = math.floor(duration * c.fps)
        self.frame_times_s = np.arange(self.n_frames) / c.fps
        self.renderer = FrameRenderer(self.scene, c.realism, c.supersampling, c.seed)
        self._offsets_s = exposure_offsets_s(_EXPOSURE_S, c.realism)
        half_l, half_w = c.rectangle_along_mm / 2, c.rectangle_across_mm / 2
        r = c.marker_radius_mm
        self.markers_w = np.array(
            [[-half_l, r, half_w], [half_l, r, half_w], [half_l, r, -half_w], [-half_l, r, -half_w]]
        )

    @cached_property
    def header(self) -> RecordingHeader:
        return RecordingHeader(
            kind="calibration",
            device=SIMULATED_DEVICE,
            camera=CameraParams.from_model(self.scene.camera),
            fps=self.config.fps,
            phases=(Phase(name="calibration", start_frame=0, end_frame=self.n_frames - 1),),
            patient={"simulated": True, "seed": self.config.seed},
        )

    def instant(self, t_s: float) -> Instant:
        """The hand (if placing) and the markers already on the floor at time ``t_s``."""
        c = self.config
        caps_a = np.zeros((0, 3))
        caps_b = np.zeros((0, 3))
        k = int(np.searchsorted(self.place_start_s, t_s, side="right")) - 1
        placed = 0
        if k >= 0:
            s = (t_s - self.place_start_s[k]) / c.placing_s
            placed = k + (1 if s >= 0.5 else 0)
            if s < 1.0:
                spot = self.markers_w[k]
                lift = _HAND_TOP_MM * (1 - math.sin(math.pi * s))
                tip = spot + np.array([0.0, 2 * c.marker_radius_mm + _ARM_RADIUS_MM + lift, 0.0])
                top = tip + np.array([0.0, _ARM_LENGTH_MM * 0.9, _ARM_LENGTH_MM * 0.44])
                caps_a = self.scene.to_camera(tip)[None, :]
                caps_b = self.scene.to_camera(top)[None, :]
        spheres = self.scene.to_camera(self.markers_w[:placed])
        radii = np.full(placed, c.marker_radius_mm)
        if c.scene.interferer:
            spheres = np.concatenate([spheres, interferer_xyz_mm(self.scene, np.array([t_s]))])
            radii = np.append(radii, c.scene.interferer_radius_mm)
        return Instant(caps_a, caps_b, np.full(caps_a.shape[0], _ARM_RADIUS_MM), spheres, radii)

    def render_frame(self, i: int) -> Frame:
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.n_frames):
            raise IndexError(f"frame index i must be in [0, {self.n_frames}), got {i!r}")
        t_mid = float(self.frame_times_s[i])
        instants = [self.instant(t_mid + o) for o in self._offsets_s]
        # The marker set must not change within one exposure: use the middle's.
        n_s = instants[len(instants) // 2].sphere_r.shape[0]
        instants = [_with_spheres(inst, instants[len(instants) // 2], n_s) for inst in instants]
        ir, depth = self.renderer.render(instants, int(i))
        return Frame(index=int(i), timestamp_us=round(t_mid * 1e6), ir=ir, depth_mm=depth)

    def frames(self) -> Iterator[Frame]:
        for i in range(self.n_frames):
            yield self.render_frame(i)

    @cached_property
    def truth(self) -> CalibrationTruth:
        c = self.config
        cam = self.scene.camera
        xyz = self.scene.to_camera(self.markers_w)
        t = self.frame_times_s
        placing = np.stack(
            [
                np.searchsorted(t, self.place_start_s),
                np.searchsorted(t, self.place_start_s + c.placing_s, side="right") - 1,
            ],
            axis=1,
        )
        still = np.searchsorted(t, self.place_start_s + c.placing_s, side="right")
        still_inst = Instant(
            np.zeros((0, 3)),
            np.zeros((0, 3)),
            np.zeros(0),
            xyz,
            np.full(N_MARKERS, c.marker_radius_mm),
        )
        frac = sphere_coverage(cam, [still_inst], c.supersampling).visible_fraction(cam)[0]
        half = c.scene.line_length_mm / 2
        re: RealismConfig = c.realism
        if c.scene.interferer:
            interferer_uv = project_points(cam, interferer_xyz_mm(self.scene, t))
        else:
            interferer_uv = np.full((len(t), 2), np.nan)
        return CalibrationTruth(
            timestamps_us=np.rint(t * 1e6).astype(np.int64),
            floor_marker_xyz_mm=xyz,
            floor_marker_uv_px=project_points(cam, xyz),
            placing_frames=placing.astype(np.int64),
            still_from_frame=still.astype(np.int64),
            marker_visible=frac >= 0.5,
            floor_normal=self.scene.floor_normal,
            floor_offset_mm=self.scene.floor_offset_mm,
            walking_line_start_xyz_mm=self.scene.to_camera(np.array([-half, 0.0, 0.0])),
            walking_line_end_xyz_mm=self.scene.to_camera(np.array([half, 0.0, 0.0])),
            marker_radius_mm=c.marker_radius_mm,
            depth_bias_mm=c.scene.depth_bias_mm * re.systematic_depth,
            depth_scale=1.0 + (c.scene.depth_scale - 1.0) * re.systematic_depth,
            interferer_uv_px=interferer_uv,
            config_json=c.model_dump_json(),
        )


def _with_spheres(inst: Instant, ref: Instant, n_s: int) -> Instant:
    return Instant(
        inst.capsule_a, inst.capsule_b, inst.capsule_r, ref.sphere_c[:n_s], ref.sphere_r[:n_s]
    )


def simulate_calibration(config: CalibrationConfig | None = None) -> SimulatedCalibration:
    """Simulate a scene-calibration recording (Alg. 4) with exact ground truth.

    Examples
    --------
    >>> cal = simulate_calibration(CalibrationConfig(seed=2))
    >>> cal.truth.floor_marker_xyz_mm.shape, cal.header.kind
    ((4, 3), 'calibration')
    """
    if config is None:
        config = CalibrationConfig()
    if not isinstance(config, CalibrationConfig):
        raise TypeError(f"config must be a CalibrationConfig, got {type(config).__name__}")
    return SimulatedCalibration(config)
