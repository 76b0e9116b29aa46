"""Settings of the simulator (not algorithm parameters: those live in ``telegait.params``).

All models are frozen pydantic models whose fields all have defaults, so
``SessionConfig()`` is a valid default session. Lengths in mm, times in s, angles in deg.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from telegait.mocap.camera import CameraModel
from telegait.recording.header import CameraParams, Device

# The serial every simulated recording carries, so that it is never mistaken for a device's.
SIMULATED_DEVICE = Device(model="Kinect v2", serial="simulated")


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _default_camera() -> CameraParams:
    return CameraParams.from_model(CameraModel.kinect_v2_default())


class SceneConfig(_Frozen):
    """The room and the sensor's pose (Ye et al. 2016, Sec. IV-A and Fig. 3).

    World frame: origin on the floor at the walking line's centre, X along the line
    (toward the image's right), Y up, Z toward the camera. The camera looks along -Z.
    """

    camera: CameraParams = Field(default_factory=_default_camera)
    camera_height_mm: float = Field(800.0, gt=100, lt=2500)
    line_distance_mm: float = Field(
        3000.0, gt=800, lt=4300, description="camera centre to the walking line, horizontal"
    )
    line_length_mm: float = Field(4000.0, gt=1000, lt=8000)
    wall_behind_line_mm: float = Field(1300.0, gt=200, lt=3000)
    camera_tilt_deg: float = Field(3.0, ge=-30, le=30, description="pitch, positive = down")
    camera_pan_deg: float = Field(0.0, ge=-30, le=30, description="yaw, positive = to the left")
    camera_roll_deg: float = Field(0.0, ge=-15, le=15)
    floor_albedo: float = Field(0.35, gt=0, le=1)
    wall_albedo: float = Field(0.6, gt=0, le=1)
    body_albedo: float = Field(0.5, gt=0, le=1)
    depth_bias_mm: float = Field(
        15.0, ge=-100, le=100, description="systematic depth error before calibration"
    )
    depth_scale: float = Field(1.005, gt=0.9, lt=1.1, description="systematic depth scale")
    interferer: bool = Field(False, description="a reflective object on the back wall")
    interferer_x_mm: float = Field(900.0, description="world X of the interfering object")
    interferer_height_mm: float = Field(1200.0, gt=0, lt=3000)
    interferer_radius_mm: float = Field(30.0, gt=2, lt=200)
    interferer_drift_mm: float = Field(
        60.0, ge=0, lt=1000, description="amplitude of its slow sideways drift (0 = static)"
    )
    interferer_period_s: float = Field(8.0, gt=0.5)
    sensor_seed: int = Field(
        0,
        ge=0,
        description="the camera's own dead and hot pixels: one sensor per home set-up, the "
        "same in its scene calibration and its sessions",
    )


class SubjectConfig(_Frozen):
    """Anthropometrics: segment lengths as fractions of body height (Winter 2009, after
    Drillis and Contini), radii of the body solids as fractions of height."""

    height_mm: float = Field(1700.0, gt=1000, lt=2300)
    thigh_ratio: float = Field(0.245, gt=0.15, lt=0.35)
    shank_ratio: float = Field(0.246, gt=0.15, lt=0.35)
    ankle_height_ratio: float = Field(0.039, gt=0.02, lt=0.07)
    foot_length_ratio: float = Field(0.152, gt=0.10, lt=0.20)
    hip_joint_width_ratio: float = Field(0.09, gt=0.05, lt=0.15)
    trunk_ratio: float = Field(0.288, gt=0.2, lt=0.4, description="hip joints to shoulders")
    shoulder_width_ratio: float = Field(0.259, gt=0.15, lt=0.35)
    upper_arm_ratio: float = Field(0.186, gt=0.12, lt=0.25)
    forearm_ratio: float = Field(0.146, gt=0.10, lt=0.20)
    hand_ratio: float = Field(0.108, gt=0.06, lt=0.15)
    pelvis_radius_ratio: float = Field(0.058, gt=0.02, lt=0.1)
    trunk_radius_ratio: float = Field(0.065, gt=0.03, lt=0.12)
    head_radius_ratio: float = Field(0.058, gt=0.03, lt=0.09)
    thigh_radius_ratio: float = Field(0.038, gt=0.015, lt=0.07)
    shank_radius_ratio: float = Field(0.026, gt=0.01, lt=0.05)
    foot_radius_ratio: float = Field(0.02, gt=0.01, lt=0.035)
    upper_arm_radius_ratio: float = Field(0.02, gt=0.01, lt=0.04)
    forearm_radius_ratio: float = Field(0.017, gt=0.008, lt=0.035)
    hand_radius_ratio: float = Field(0.014, gt=0.006, lt=0.03)


class GaitConfig(_Frozen):
    """Walking pattern. Inputs are ``speed_m_s`` and ``cadence_steps_min``; the mean step
    length follows as ``speed * 60 / cadence``.

    With ``SessionConfig.gait == "hemiparetic"`` the ``paretic_side`` takes a shorter
    step and has a shorter stance (the other side a longer one), reduced swing knee
    flexion and push-off, and swings with circumduction.
    """

    speed_m_s: float = Field(1.0, ge=0.3, le=1.6)
    cadence_steps_min: float = Field(105.0, ge=70, le=130)
    stance_fraction: float = Field(0.6, gt=0.5, lt=0.75)
    swing_knee_flexion_deg: float = Field(60.0, ge=15, le=75)
    heel_strike_pitch_deg: float = Field(18.0, ge=0, le=35, description="foot pitch at HS")
    toe_off_pitch_deg: float = Field(35.0, ge=5, le=60, description="toe-down pitch at TO")
    trunk_lean_deg: float = Field(3.0, ge=-10, le=20)
    arm_swing_deg: float = Field(18.0, ge=0, le=45)
    pelvis_drop_mm: float = Field(15.0, ge=0, le=60)
    pelvis_bounce_mm: float = Field(12.0, ge=0, le=40)
    pelvis_sway_mm: float = Field(20.0, ge=0, le=60)
    paretic_side: Literal["R", "L"] = "L"
    paretic_step_ratio: float = Field(0.8, gt=0.4, le=1.0, description="paretic/other step")
    paretic_stance_fraction: float = Field(0.56, gt=0.45, lt=0.75)
    nonparetic_stance_fraction: float = Field(0.68, gt=0.5, lt=0.8)
    paretic_knee_flexion_deg: float = Field(30.0, ge=10, le=70)
    paretic_toe_off_pitch_deg: float = Field(15.0, ge=5, le=60)
    paretic_heel_strike_pitch_deg: float = Field(6.0, ge=0, le=35)
    circumduction_mm: float = Field(50.0, ge=0, le=150)


class RealismConfig(_Frozen):
    """One scale per sensor effect: 0 = off, 1 = default, > 1 stronger.

    ``RealismConfig.ideal()`` turns every effect off: depth is then the geometric z-buffer
    (rounded to mm) except where IR saturates, which the sensor always reports as 0.
    """

    ir_noise: float = Field(1.0, ge=0)
    depth_noise: float = Field(1.0, ge=0)
    illumination_falloff: float = Field(1.0, ge=0)
    motion_blur: float = Field(1.0, ge=0)
    marker_bloom: float = Field(1.0, ge=0)
    dark_core: float = Field(0.0, ge=0, description="off by default (iai_kinect2#398 variant)")
    hole_growth: float = Field(1.0, ge=0)
    edge_artifacts: float = Field(1.0, ge=0)
    dead_pixels: float = Field(1.0, ge=0)
    hot_pixels: float = Field(1.0, ge=0)
    low_amplitude_invalid: float = Field(1.0, ge=0)
    systematic_depth: float = Field(1.0, ge=0)

    @classmethod
    def ideal(cls) -> RealismConfig:
        """Every effect off."""
        return cls(**{name: 0.0 for name in cls.model_fields})


class MarkerConfig(_Frozen):
    protocol: str = "sagittal-12"
    radius_mm: float = Field(12.5, gt=3, le=30, description="12.5 = 25 mm markers, 7 = 14 mm")
    supersampling: int = Field(6, ge=2, le=16, description="sub-samples per pixel side")


class SessionConfig(_Frozen):
    """A home session: static stand, then walking passes (see ``docs/simulator.md``)."""

    seed: int = 0
    gait: Literal["normal", "hemiparetic"] = "normal"
    scene: SceneConfig = SceneConfig()
    subject: SubjectConfig = SubjectConfig()
    walking: GaitConfig = GaitConfig()
    markers: MarkerConfig = MarkerConfig()
    realism: RealismConfig = RealismConfig()
    fps: float = Field(30.0, gt=0, le=120)
    exposure_ms: float = Field(12.0, ge=0, le=33, description="motion-blur window per frame")
    static_s: float = Field(3.0, ge=0.5, le=30)
    n_passes: int = Field(3, ge=1, le=20)
    turn_s: float = Field(1.5, ge=0.5, le=5)
    first_direction: Literal[1, -1] = 1
    end_stand_s: float = Field(0.5, ge=0, le=10)


class CalibrationConfig(_Frozen):
    """A scene-calibration recording (Alg. 4): empty scene, then four floor markers placed
    one at a time at the corners of a rectangle centred on the walking line."""

    seed: int = 0
    scene: SceneConfig = SceneConfig()
    realism: RealismConfig = RealismConfig()
    fps: float = Field(30.0, gt=0, le=120)
    marker_radius_mm: float = Field(12.5, gt=3, le=30)
    supersampling: int = Field(6, ge=2, le=16)
    rectangle_along_mm: float = Field(3000.0, gt=200, lt=8000)
    rectangle_across_mm: float = Field(500.0, gt=100, lt=3000)
    empty_s: float = Field(1.5, ge=0.2, le=10)
    placing_s: float = Field(1.5, ge=0.3, le=10)
    still_s: float = Field(1.5, ge=0.3, le=10)
