"""Labelled 3D marker trajectories: the input of the gait analysis (paper Sec. IV-C).

Convention
----------
* ``xyz_mm`` has shape (F, M, 3): F frames, M markers, millimetres in any right-handed frame
  (camera space of :mod:`telegait.mocap.camera`, or a lab frame). NaN marks a missing sample.
* The floor is the plane ``floor_normal . p + floor_offset_mm = 0`` with ``floor_normal`` a unit
  vector pointing **up**, so the height of a point above the floor is
  ``floor_normal . p + floor_offset_mm``. No function of :mod:`telegait.gait` assumes an axis.
* Marker names follow the sagittal-12 protocol: ``R_SHO R_HIP R_KNEE R_ANKLE R_HEEL R_TOE`` and
  the same with ``L_``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

SIDES = ("R", "L")
SEGMENT_MARKERS = ("SHO", "HIP", "KNEE", "ANKLE", "HEEL", "TOE")


class TrajectoryError(ValueError):
    """Raised when marker trajectories cannot be analysed (wrong shapes, missing markers)."""


@dataclass(frozen=True)
class MarkerTrajectories:
    """Labelled marker trajectories with the floor they walk on.

    Parameters
    ----------
    t_s : ndarray of shape (F,), float
        Strictly increasing sample times in seconds (may be jittered).
    marker_names : tuple of str, length M
        Marker labels, e.g. ``"R_HEEL"``.
    xyz_mm : ndarray of shape (F, M, 3), float
        Marker centres in millimetres; NaN = missing.
    floor_normal : ndarray of shape (3,)
        Unit normal of the floor pointing up (normalised on construction).
    floor_offset_mm : float
        Plane offset: ``p`` is on the floor when ``floor_normal . p + floor_offset_mm == 0``.
    filled : ndarray of shape (F, M), bool, optional
        True where a sample was interpolated over a gap rather than measured.
    lateral_from_planes : bool, optional
        True when the markers' coordinate across the walk was set from sagittal planes rather
        than measured (the product pipeline puts labelled markers on their planes,
        :func:`telegait.gait.pipeline.place_on_planes`); the events then ignore it.
    circumducting_sides : tuple of str, optional
        The sides (``"R"``, ``"L"``) whose foot markers were put on planes that swing out with
        the foot (:func:`telegait.gait.foot_planes.swinging_foot_planes`): their HEEL-marker
        strikes are off by the placement, so the other feet's give the marker-to-rocker-point
        strike offset (:func:`telegait.gait.events.marker_strike_offset_s`).

    Examples
    --------
    >>> t = np.arange(3) / 30.0
    >>> tr = MarkerTrajectories(t, ("R_HEEL",), np.zeros((3, 1, 3)), np.array([0, 0, 1.0]), 0.0)
    >>> tr.height_mm("R_HEEL").tolist()
    [0.0, 0.0, 0.0]
    """

    t_s: NDArray[np.float64]
    marker_names: tuple[str, ...]
    xyz_mm: NDArray[np.float64]
    floor_normal: NDArray[np.float64]
    floor_offset_mm: float
    filled: NDArray[np.bool_] = field(default=None)  # type: ignore[assignment]
    lateral_from_planes: bool = False
    circumducting_sides: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        t_s = np.asarray(self.t_s, dtype=np.float64)
        xyz_mm = np.asarray(self.xyz_mm, dtype=np.float64)
        names = tuple(str(n) for n in self.marker_names)
        normal = np.asarray(self.floor_normal, dtype=np.float64)
        if t_s.ndim != 1 or t_s.size < 2:
            raise TrajectoryError(f"t_s must have shape (F,) with F >= 2, got {t_s.shape}")
        if not np.all(np.isfinite(t_s)) or np.any(np.diff(t_s) <= 0):
            raise TrajectoryError("t_s must be finite and strictly increasing")
        if xyz_mm.shape != (t_s.size, len(names), 3):
            raise TrajectoryError(
                f"xyz_mm must have shape (F, M, 3) = ({t_s.size}, {len(names)}, 3), "
                f"got {xyz_mm.shape}"
            )
        if len(set(names)) != len(names):
            raise TrajectoryError(f"marker_names must be unique, got {names}")
        norm = float(np.linalg.norm(normal)) if normal.shape == (3,) else 0.0
        if normal.shape != (3,) or not np.isfinite(norm) or norm < 1e-9:
            raise TrajectoryError(f"floor_normal must be a non-zero (3,) vector, got {normal}")
        if not np.isfinite(self.floor_offset_mm):
            raise TrajectoryError("floor_offset_mm must be finite")
        filled = (
            np.zeros(xyz_mm.shape[:2], dtype=bool)
            if self.filled is None
            else np.asarray(self.filled, dtype=bool)
        )
        if filled.shape != xyz_mm.shape[:2]:
            raise TrajectoryError(f"filled must have shape (F, M), got {filled.shape}")
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "xyz_mm", xyz_mm)
        object.__setattr__(self, "marker_names", names)
        object.__setattr__(self, "floor_normal", normal / norm)
        object.__setattr__(self, "floor_offset_mm", float(self.floor_offset_mm))
        object.__setattr__(self, "filled", filled)
        sides = tuple(str(x) for x in self.circumducting_sides)
        if not set(sides) <= {"R", "L"}:
            raise TrajectoryError(f"circumducting_sides must be 'R' and/or 'L', got {sides}")
        object.__setattr__(self, "circumducting_sides", sides)

    @property
    def n_frames(self) -> int:
        return int(self.t_s.size)

    def index(self, name: str) -> int:
        """Column of marker ``name``; raises :class:`TrajectoryError` naming it if absent."""
        try:
            return self.marker_names.index(name)
        except ValueError:
            raise TrajectoryError(f"marker {name!r} not in marker_names") from None

    def has(self, name: str) -> bool:
        return name in self.marker_names

    def marker(self, name: str) -> NDArray[np.float64]:
        """Trajectory of one marker, shape (F, 3), mm (a copy)."""
        return self.xyz_mm[:, self.index(name)].copy()

    def height_mm(self, name: str) -> NDArray[np.float64]:
        """Height of one marker above the floor, shape (F,), mm."""
        return self.marker(name) @ self.floor_normal + self.floor_offset_mm

    def with_xyz(
        self, t_s: NDArray[np.float64], xyz_mm: NDArray[np.float64], filled: NDArray[np.bool_]
    ) -> MarkerTrajectories:
        """The same markers and floor with new samples (gap-filled or resampled)."""
        return MarkerTrajectories(
            t_s,
            self.marker_names,
            xyz_mm,
            self.floor_normal,
            self.floor_offset_mm,
            filled,
            self.lateral_from_planes,
            self.circumducting_sides,
        )


def horizontal(v: NDArray[np.float64], floor_normal: NDArray[np.float64]) -> NDArray[np.float64]:
    """Component of vectors ``v`` (..., 3) in the floor plane (removes the normal part)."""
    return v - (v @ floor_normal)[..., None] * floor_normal
