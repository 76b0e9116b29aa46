"""Ground truth that travels beside a simulated recording (never inside it).

Both truths save to one ``.npz`` with named array keys and a ``meta_json`` key holding
the scalars and lists: dict-of-array fields are stored as ``<field>__<key>``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

T = TypeVar("T", bound="_NpzTruth")


class _NpzTruth:
    def save(self, path: str | Path) -> None:
        """Write the truth to ``path`` (``.npz``)."""
        arrays: dict[str, NDArray[Any]] = {}
        meta: dict[str, Any] = {}
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                arrays[f.name] = value
            elif (
                isinstance(value, dict)
                and value
                and isinstance(next(iter(value.values())), np.ndarray)
            ):
                meta.setdefault("_dict_fields", []).append(f.name)
                for k, v in value.items():
                    arrays[f"{f.name}__{k}"] = v
            else:
                meta[f.name] = value
        arrays["meta_json"] = np.array(json.dumps(meta))
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load(cls: type[T], path: str | Path) -> T:
        """Read a truth written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta_json"]))
            dict_fields = meta.pop("_dict_fields", [])
            values: dict[str, Any] = {}
            for f in fields(cls):  # type: ignore[arg-type]
                if f.name in dict_fields:
                    prefix = f"{f.name}__"
                    values[f.name] = {
                        k[len(prefix) :]: data[k] for k in data.files if k.startswith(prefix)
                    }
                elif f.name in data.files:
                    values[f.name] = data[f.name]
                else:
                    values[f.name] = _from_json(f.name, meta[f.name])
        return cls(**values)


def _from_json(name: str, value: Any) -> Any:
    if name == "marker_names":
        return tuple(value)
    if name in ("passes", "steps"):
        return [tuple(v) for v in value]
    return value


@dataclass
class SessionTruth(_NpzTruth):
    """Exact truth of a simulated session (F frames, M markers; camera space, mm).

    Attributes
    ----------
    marker_names : tuple of str, (M,)
        Protocol order ("R_SHO" ... "L_TOE").
    timestamps_us : ndarray (F,), int64
        Frame times (mid-exposure), microseconds from the start.
    marker_xyz_mm : ndarray (F, M, 3)
        Sphere centres at each frame's mid-exposure.
    marker_base_xyz_mm : ndarray (F, M, 3)
        Skin points under the markers.
    marker_uv_px : ndarray (F, M, 2)
        Projection of the centres into the distorted image.
    marker_visible : ndarray (F, M), bool
        At least half of the marker's image area unoccluded and inside the image.
    marker_visible_fraction : ndarray (F, M)
        That fraction.
    marker_radius_mm : float
    floor_normal : ndarray (3,)
        Unit, up, camera space; floor points p satisfy ``floor_normal @ p + floor_offset_mm
        == 0``.
    floor_offset_mm : float
    line_direction : ndarray (3,)
        Unit vector along the walking line toward the image's right (direction +1),
        camera space; ``e_fwd`` of a pass is ``direction * line_direction``.
    passes : list of (start_s, end_s, direction)
        direction +1 = moving toward the image's right.
    heel_strike_s, toe_off_s : dict "R"/"L" -> ndarray (n,)
    strides : dict "R"/"L" -> ndarray (n, 5)
        Columns: start HS time s, end HS time s, stride length mm, stance s, swing s.
    steps : list of (t_s, side, length_mm, steady)
        Every heel strike with its step length along the progression (footprint to
        footprint); ``steady`` is False for the first step of a pass and the last two
        (the closing step brings the feet side by side).
    speed_m_s, cadence_steps_min : float
        From the steady strides and steps.
    angles_t_s : ndarray (K,)
        100 Hz time base of ``angles_deg``.
    angles_deg : dict name -> ndarray (K,)
        "R_hip_flexion", "R_knee_flexion", "R_ankle_dorsiflexion", "L_..." (see
        :mod:`telegait.simulate.angles`).
    frame_angles_deg : dict name -> ndarray (F,)
        The same at frame times.
    interferer_uv_px : ndarray (F, 2)
        Image position of the interfering reflective object, NaN if disabled.
    depth_bias_mm, depth_scale : float
        Systematic depth error applied to the depth images: ``depth = scale * z + bias``.
    protocol : str
    cluster_modes : list of str, (M,)
        Alg. 3 cluster mode of each marker.
    config_json : str
        The :class:`SessionConfig` that produced the session.
    """

    marker_names: tuple[str, ...]
    timestamps_us: NDArray[np.int64]
    marker_xyz_mm: NDArray[np.float64]
    marker_base_xyz_mm: NDArray[np.float64]
    marker_uv_px: NDArray[np.float64]
    marker_visible: NDArray[np.bool_]
    marker_visible_fraction: NDArray[np.float64]
    marker_radius_mm: float
    floor_normal: NDArray[np.float64]
    floor_offset_mm: float
    line_direction: NDArray[np.float64]
    passes: list[tuple[float, float, int]]
    heel_strike_s: dict[str, NDArray[np.float64]]
    toe_off_s: dict[str, NDArray[np.float64]]
    strides: dict[str, NDArray[np.float64]]
    steps: list[tuple[float, str, float, bool]]
    speed_m_s: float
    cadence_steps_min: float
    angles_t_s: NDArray[np.float64]
    angles_deg: dict[str, NDArray[np.float64]]
    frame_angles_deg: dict[str, NDArray[np.float64]]
    interferer_uv_px: NDArray[np.float64]
    depth_bias_mm: float
    depth_scale: float
    protocol: str
    cluster_modes: list[str]
    config_json: str


@dataclass
class CalibrationTruth(_NpzTruth):
    """Exact truth of a simulated scene-calibration recording (Alg. 4).

    Attributes
    ----------
    timestamps_us : ndarray (F,), int64
    floor_marker_xyz_mm : ndarray (C, 3)
        Centres of the calibration marker spheres resting on the floor, camera space.
    floor_marker_uv_px : ndarray (C, 2)
        Their projections into the distorted image.
    placing_frames : ndarray (C, 2), int
        First and last frame (inclusive) during which marker c is being placed (a hand
        moves in the scene).
    still_from_frame : ndarray (C,), int
        First frame from which the scene is still with marker c lying on the floor.
    marker_visible : ndarray (C,), bool
    floor_normal : ndarray (3,)
    floor_offset_mm : float
    walking_line_start_xyz_mm, walking_line_end_xyz_mm : ndarray (3,)
        Ends of the walking line on the floor, camera space.
    marker_radius_mm : float
    depth_bias_mm, depth_scale : float
    interferer_uv_px : ndarray (F, 2)
    config_json : str
    """

    timestamps_us: NDArray[np.int64]
    floor_marker_xyz_mm: NDArray[np.float64]
    floor_marker_uv_px: NDArray[np.float64]
    placing_frames: NDArray[np.int64]
    still_from_frame: NDArray[np.int64]
    marker_visible: NDArray[np.bool_]
    floor_normal: NDArray[np.float64]
    floor_offset_mm: float
    walking_line_start_xyz_mm: NDArray[np.float64]
    walking_line_end_xyz_mm: NDArray[np.float64]
    marker_radius_mm: float
    depth_bias_mm: float
    depth_scale: float
    interferer_uv_px: NDArray[np.float64]
    config_json: str
