"""The subject's body: segment dimensions, solids (capsules) and marker placement.

Dimensions follow Winter's (2009) segment-length fractions of body height (after Drillis
and Contini); every solid is a capsule (a sphere swept along a segment), which makes the
ray casting exact and cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from telegait.protocols import MarkerProtocol
from telegait.simulate.config import SubjectConfig

SIDES = ("R", "L")


@dataclass(frozen=True)
class BodyDims:
    """Segment lengths and solid radii in mm (see :class:`SubjectConfig`)."""

    thigh_mm: float
    shank_mm: float
    ankle_height_mm: float
    foot_length_mm: float
    hip_half_width_mm: float
    trunk_mm: float
    shoulder_half_width_mm: float
    upper_arm_mm: float
    forearm_mm: float
    hand_mm: float
    pelvis_r_mm: float
    trunk_r_mm: float
    head_r_mm: float
    thigh_r_mm: float
    shank_r_mm: float
    foot_r_mm: float
    upper_arm_r_mm: float
    forearm_r_mm: float
    hand_r_mm: float

    @classmethod
    def from_subject(cls, s: SubjectConfig) -> BodyDims:
        h = s.height_mm
        return cls(
            thigh_mm=s.thigh_ratio * h,
            shank_mm=s.shank_ratio * h,
            ankle_height_mm=s.ankle_height_ratio * h,
            foot_length_mm=s.foot_length_ratio * h,
            hip_half_width_mm=s.hip_joint_width_ratio * h / 2,
            trunk_mm=s.trunk_ratio * h,
            shoulder_half_width_mm=s.shoulder_width_ratio * h / 2,
            upper_arm_mm=s.upper_arm_ratio * h,
            forearm_mm=s.forearm_ratio * h,
            hand_mm=s.hand_ratio * h,
            pelvis_r_mm=s.pelvis_radius_ratio * h,
            trunk_r_mm=s.trunk_radius_ratio * h,
            head_r_mm=s.head_radius_ratio * h,
            thigh_r_mm=s.thigh_radius_ratio * h,
            shank_r_mm=s.shank_radius_ratio * h,
            foot_r_mm=s.foot_radius_ratio * h,
            upper_arm_r_mm=s.upper_arm_radius_ratio * h,
            forearm_r_mm=s.forearm_radius_ratio * h,
            hand_r_mm=s.hand_radius_ratio * h,
        )

    @property
    def leg_mm(self) -> float:
        return self.thigh_mm + self.shank_mm

    @property
    def foot_axis_mm(self) -> float:
        """Distance between the heel and toe centres of the foot capsule."""
        return self.foot_length_mm - 2 * self.foot_r_mm

    @property
    def ankle_along_mm(self) -> float:
        """Ankle joint ahead of the heel centre along the foot axis (20 % of foot length
        from the back of the heel)."""
        return 0.2 * self.foot_length_mm - self.foot_r_mm

    @property
    def ankle_above_mm(self) -> float:
        """Ankle joint above the foot axis (the axis is ``foot_r_mm`` above the sole)."""
        return self.ankle_height_mm - self.foot_r_mm

    @property
    def toe5_along_mm(self) -> float:
        """Fifth metatarsal head ahead of the heel centre (72 % of foot length)."""
        return 0.72 * self.foot_length_mm - self.foot_r_mm

    def skin_radius_mm(self, anchor: str) -> float:
        """Distance from an anchor point on a segment's axis to the skin."""
        return {
            "shoulder": self.upper_arm_r_mm,
            "hip": max(self.pelvis_r_mm, self.thigh_r_mm),
            "knee": max(self.thigh_r_mm, self.shank_r_mm),
            "ankle": self.shank_r_mm,
            "heel": self.foot_r_mm,
            "toe5": self.foot_r_mm,
        }[anchor]


@dataclass(frozen=True)
class Skeleton:
    """Joint positions over time, world frame, mm. Every array has shape (T, 3).

    ``fwd``/``up``/``right`` are the body's heading frame (unit vectors), ``trunk_axis``
    points from the pelvis to the neck, ``foot_axis[s]`` from heel centre to toe centre.
    Per-side entries are dicts keyed by "R"/"L".
    """

    fwd: NDArray[np.float64]
    right: NDArray[np.float64]
    pelvis: NDArray[np.float64]
    trunk_axis: NDArray[np.float64]
    neck: NDArray[np.float64]
    head: NDArray[np.float64]
    hip: dict[str, NDArray[np.float64]]
    knee: dict[str, NDArray[np.float64]]
    ankle: dict[str, NDArray[np.float64]]
    heel: dict[str, NDArray[np.float64]]
    toe: dict[str, NDArray[np.float64]]
    toe5: dict[str, NDArray[np.float64]]
    foot_axis: dict[str, NDArray[np.float64]]
    shoulder: dict[str, NDArray[np.float64]]
    elbow: dict[str, NDArray[np.float64]]
    wrist: dict[str, NDArray[np.float64]]
    fingertip: dict[str, NDArray[np.float64]]

    def lateral(self, side: str) -> NDArray[np.float64]:
        """Unit vector out of the body's side ``side`` (horizontal), shape (T, 3)."""
        return self.right if side == "R" else -self.right


@dataclass(frozen=True)
class Capsules:
    """The body's solids at T instants: axis end points (T, K, 3) and radii (K,)."""

    names: tuple[str, ...]
    a_mm: NDArray[np.float64]
    b_mm: NDArray[np.float64]
    radius_mm: NDArray[np.float64]


def body_capsules(sk: Skeleton, dims: BodyDims) -> Capsules:
    """Capsules of trunk, pelvis, head and limbs for a skeleton (world frame)."""
    names: list[str] = []
    ends: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    radii: list[float] = []

    def add(name: str, a: NDArray[np.float64], b: NDArray[np.float64], r: float) -> None:
        names.append(name)
        ends.append((a, b))
        radii.append(r)

    add("pelvis", sk.hip["R"], sk.hip["L"], dims.pelvis_r_mm)
    trunk_bottom = sk.pelvis + sk.trunk_axis * dims.pelvis_r_mm
    trunk_top = sk.neck - sk.trunk_axis * dims.trunk_r_mm * 0.7
    add("trunk", trunk_bottom, trunk_top, dims.trunk_r_mm)
    add("neck", sk.neck - sk.trunk_axis * 20.0, sk.head, dims.head_r_mm * 0.45)
    add("head", sk.head, sk.head + sk.trunk_axis * dims.head_r_mm * 0.35, dims.head_r_mm)
    for s in SIDES:
        add(f"{s}_thigh", sk.hip[s], sk.knee[s], dims.thigh_r_mm)
        add(f"{s}_shank", sk.knee[s], sk.ankle[s], dims.shank_r_mm)
        add(f"{s}_foot", sk.heel[s], sk.toe[s], dims.foot_r_mm)
        add(f"{s}_upper_arm", sk.shoulder[s], sk.elbow[s], dims.upper_arm_r_mm)
        add(f"{s}_forearm", sk.elbow[s], sk.wrist[s], dims.forearm_r_mm)
        add(f"{s}_hand", sk.wrist[s], sk.fingertip[s], dims.hand_r_mm)
    return Capsules(
        names=tuple(names),
        a_mm=np.stack([e[0] for e in ends], axis=1),
        b_mm=np.stack([e[1] for e in ends], axis=1),
        radius_mm=np.array(radii),
    )


def marker_points(
    sk: Skeleton, dims: BodyDims, protocol: MarkerProtocol, radius_mm: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Marker sphere centres and the skin points under them (world frame).

    A marker's base is its anchor point moved along its direction by the skin radius of
    the anchor plus the protocol's ``offset_mm``; the centre lies a further
    ``radius_mm`` out.

    Returns
    -------
    centres_mm, bases_mm : ndarray of shape (T, M, 3)
    """
    centres = []
    bases = []
    for m in protocol.markers:
        s = m.side
        anchor = {
            "shoulder": sk.shoulder[s],
            "hip": sk.hip[s],
            "knee": sk.knee[s],
            "ankle": sk.ankle[s],
            "heel": sk.heel[s],
            "toe5": sk.toe5[s],
        }[m.anchor]
        direction = {
            "up": sk.trunk_axis,
            "lateral": sk.lateral(s),
            "posterior": -sk.foot_axis[s],
        }[m.direction]
        base = anchor + direction * (dims.skin_radius_mm(m.anchor) + m.offset_mm)
        bases.append(base)
        centres.append(base + direction * radius_mm)
    return np.stack(centres, axis=1), np.stack(bases, axis=1)
