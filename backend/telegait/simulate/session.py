"""A simulated home session: header, lazily rendered frames and exact ground truth."""

from __future__ import annotations

import math
from collections.abc import Iterator
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import project_points
from telegait.protocols import load_protocol
from telegait.recording.header import CameraParams, Frame, Phase, RecordingHeader, Subject
from telegait.simulate.angles import sagittal_angles
from telegait.simulate.body import SIDES, BodyDims, body_capsules, marker_points
from telegait.simulate.config import SIMULATED_DEVICE, SessionConfig
from telegait.simulate.motion import SessionMotion
from telegait.simulate.raster import Instant, sphere_coverage
from telegait.simulate.render import FrameRenderer, exposure_offsets_s
from telegait.simulate.scene import UP, Scene
from telegait.simulate.truth import SessionTruth

ANGLE_RATE_HZ = 100.0
_VISIBILITY_CHUNK = 40


class SimulatedSession:
    """A session of :class:`SessionConfig`; frames render on demand.

    Attributes
    ----------
    header : RecordingHeader
    n_frames : int
    truth : SessionTruth
    """

    def __init__(self, config: SessionConfig) -> None:
        self.config = config
        self.scene = Scene(config.scene)
        self.dims = BodyDims.from_subject(config.subject)
        self.protocol = load_protocol(config.markers.protocol)
        self.motion = SessionMotion(config, self.dims)
        self.n_frames = math.floor(self.motion.duration_s * config.fps)
        self.frame_times_s = np.arange(self.n_frames) / config.fps
        self.renderer = FrameRenderer(
            self.scene, config.realism, config.markers.supersampling, config.seed
        )
        self._offsets_s = exposure_offsets_s(config.exposure_ms / 1000.0, config.realism)

    @cached_property
    def header(self) -> RecordingHeader:
        static_end = int(np.searchsorted(self.frame_times_s, self.config.static_s)) - 1
        return RecordingHeader(
            kind="session",
            device=SIMULATED_DEVICE,
            camera=CameraParams.from_model(self.scene.camera),
            fps=self.config.fps,
            phases=(
                Phase(name="static", start_frame=0, end_frame=static_end),
                Phase(name="walk", start_frame=static_end + 1, end_frame=self.n_frames - 1),
            ),
            subject=Subject(
                height_mm=self.config.subject.height_mm, leg_length_mm=self.dims.leg_mm
            ),
            patient={"simulated": True, "gait": self.config.gait, "seed": self.config.seed},
        )

    # ----- solids ---------------------------------------------------------------------
    def instants(self, t_s: NDArray[np.float64]) -> list[Instant]:
        """Body capsules and marker (+ interferer) spheres in camera space at times t_s."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        sk = self.motion.skeleton(t)
        caps = body_capsules(sk, self.dims)
        centres, _ = marker_points(sk, self.dims, self.protocol, self.config.markers.radius_mm)
        a = self.scene.to_camera(caps.a_mm)
        b = self.scene.to_camera(caps.b_mm)
        spheres = self.scene.to_camera(centres)
        radii = np.full(spheres.shape[1], self.config.markers.radius_mm)
        if self.config.scene.interferer:
            spheres = np.concatenate([spheres, self.interferer_xyz_mm(t)[:, None, :]], axis=1)
            radii = np.append(radii, self.config.scene.interferer_radius_mm)
        return [Instant(a[i], b[i], caps.radius_mm, spheres[i], radii) for i in range(t.shape[0])]

    def interferer_xyz_mm(self, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Centre of the interfering reflective object, camera space, (T, 3)."""
        return interferer_xyz_mm(self.scene, np.asarray(t_s, dtype=np.float64))

    # ----- frames ---------------------------------------------------------------------
    def render_frame(self, i: int) -> Frame:
        """Render frame ``i`` (0 <= i < n_frames)."""
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.n_frames):
            raise IndexError(f"frame index i must be in [0, {self.n_frames}), got {i!r}")
        t_mid = self.frame_times_s[i]
        ir, depth = self.renderer.render(self.instants(t_mid + self._offsets_s), int(i))
        stamp = round(t_mid * 1e6)
        return Frame(index=int(i), timestamp_us=stamp, ir=ir, depth_mm=depth)

    def frames(self) -> Iterator[Frame]:
        """All frames in order, rendered lazily."""
        for i in range(self.n_frames):
            yield self.render_frame(i)

    def zbuffer_mm(self, i: int) -> NDArray[np.float64]:
        """Geometric depth (mm, float) of frame ``i`` at mid-exposure, no sensor effects."""
        return self.renderer.zbuffer_mm(self.instants(self.frame_times_s[i : i + 1])[0])

    # ----- truth ----------------------------------------------------------------------
    @cached_property
    def truth(self) -> SessionTruth:
        return _session_truth(self)


def interferer_xyz_mm(scene: Scene, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
    c = scene.config
    x = c.interferer_x_mm + c.interferer_drift_mm * np.sin(2 * np.pi * t_s / c.interferer_period_s)
    world = np.stack(
        [
            x,
            np.full_like(t_s, c.interferer_height_mm),
            np.full_like(t_s, -c.wall_behind_line_mm + c.interferer_radius_mm + 5.0),
        ],
        axis=-1,
    )
    return scene.to_camera(world)


def _session_truth(sim: SimulatedSession) -> SessionTruth:
    cfg = sim.config
    scene = sim.scene
    cam = scene.camera
    t_f = sim.frame_times_s
    sk = sim.motion.skeleton(t_f)
    centres_w, bases_w = marker_points(sk, sim.dims, sim.protocol, cfg.markers.radius_mm)
    xyz = scene.to_camera(centres_w)
    base = scene.to_camera(bases_w)
    uv = project_points(cam, xyz)
    n_m = xyz.shape[1]
    frac = np.zeros((len(t_f), n_m))
    for start in range(0, len(t_f), _VISIBILITY_CHUNK):
        inst = sim.instants(t_f[start : start + _VISIBILITY_CHUNK])
        cov = sphere_coverage(cam, inst, cfg.markers.supersampling)
        frac[start : start + len(inst)] = cov.visible_fraction(cam)[:, :n_m]
    names = sim.protocol.marker_names
    up_c = scene.floor_normal
    fwd_f = scene.vector_to_camera(sk.fwd)
    frame_angles = sagittal_angles(xyz, names, fwd_f, up_c)
    t_a = np.arange(0.0, sim.motion.duration_s, 1.0 / ANGLE_RATE_HZ)
    sk_a = sim.motion.skeleton(t_a)
    c_a, _ = marker_points(sk_a, sim.dims, sim.protocol, cfg.markers.radius_mm)
    angles = sagittal_angles(c_a, names, sk_a.fwd, UP)

    passes = []
    hs: dict[str, list[float]] = {s: [] for s in SIDES}
    to: dict[str, list[float]] = {s: [] for s in SIDES}
    strides: dict[str, list[list[float]]] = {s: [] for s in SIDES}
    steps: list[tuple[float, str, float, bool]] = []
    steady_strides: list[tuple[float, float]] = []
    for plan in sim.motion.passes:
        passes.append((plan.t_start, plan.t_end, int(plan.direction)))
        prev_hs: dict[str, tuple[float, float, bool] | None] = {s: None for s in SIDES}
        for st in plan.steps:
            hs[st.side].append(st.t_hs)
            to[st.side].append(st.t_to)
            steps.append((st.t_hs, st.side, st.length_mm, st.steady))
            p = prev_hs[st.side]
            if p is not None:
                stance = st.t_to - p[0]
                stride = [p[0], st.t_hs, st.a_mm - p[1], stance, st.t_hs - st.t_to]
                strides[st.side].append(stride)
                if p[2] and st.steady:
                    steady_strides.append((stride[2], stride[1] - stride[0]))
            prev_hs[st.side] = (st.t_hs, st.a_mm, st.steady)
    if steady_strides:
        lengths, durations = np.array(steady_strides).T
        speed = float(lengths.mean() / durations.mean() / 1000.0)
        cadence = float(120.0 / durations.mean())
    else:
        speed = cadence = float("nan")
    if cfg.scene.interferer:
        interferer_uv = project_points(cam, interferer_xyz_mm(scene, t_f))
    else:
        interferer_uv = np.full((len(t_f), 2), np.nan)
    re = cfg.realism
    return SessionTruth(
        marker_names=names,
        timestamps_us=np.rint(t_f * 1e6).astype(np.int64),
        marker_xyz_mm=xyz,
        marker_base_xyz_mm=base,
        marker_uv_px=uv,
        marker_visible=frac >= 0.5,
        marker_visible_fraction=frac,
        marker_radius_mm=cfg.markers.radius_mm,
        floor_normal=up_c,
        floor_offset_mm=scene.floor_offset_mm,
        line_direction=scene.vector_to_camera(np.array([1.0, 0.0, 0.0])),
        passes=passes,
        heel_strike_s={s: np.array(v) for s, v in hs.items()},
        toe_off_s={s: np.array(v) for s, v in to.items()},
        strides={s: np.array(v).reshape(-1, 5) for s, v in strides.items()},
        steps=steps,
        speed_m_s=speed,
        cadence_steps_min=cadence,
        angles_t_s=t_a,
        angles_deg=angles,
        frame_angles_deg=frame_angles,
        interferer_uv_px=interferer_uv,
        depth_bias_mm=cfg.scene.depth_bias_mm * re.systematic_depth,
        depth_scale=1.0 + (cfg.scene.depth_scale - 1.0) * re.systematic_depth,
        protocol=sim.protocol.name,
        cluster_modes=[m.cluster_mode for m in sim.protocol.markers],
        config_json=cfg.model_dump_json(),
    )


def simulate_session(config: SessionConfig | None = None) -> SimulatedSession:
    """Simulate a Kinect v2 home session with exact ground truth.

    Parameters
    ----------
    config : SessionConfig, optional
        Defaults to ``SessionConfig()``.

    Returns
    -------
    SimulatedSession
        ``.header``, ``.n_frames``, ``.frames()``, ``.render_frame(i)``, ``.truth``.

    Examples
    --------
    >>> sim = simulate_session(SessionConfig(seed=1, n_passes=1))
    >>> sim.header.phases[0].name, sim.truth.marker_names[0]
    ('static', 'R_SHO')
    """
    if config is None:
        config = SessionConfig()
    if not isinstance(config, SessionConfig):
        raise TypeError(f"config must be a SessionConfig, got {type(config).__name__}")
    return SimulatedSession(config)
