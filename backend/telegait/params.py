"""Table I of Ye et al. (2016): every parameter of Algorithms 1-6, once.

Each field carries the paper's symbol, its unit, the algorithm that uses it and where its
value comes from. The algorithms take these models as arguments; nothing else in the code
base spells a Table I value. A ``GaitReport`` stores the :class:`PipelineParams` it was
computed with, so any analysis can be reproduced.

Where the paper is ambiguous the choice is stated in the field's ``source``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field


def _param(
    default: Any, *, symbol: str, unit: str, algorithm: str, meaning: str, source: str, **kw: Any
) -> Any:
    return Field(
        default,
        description=meaning,
        json_schema_extra={
            "symbol": symbol,
            "unit": unit,
            "algorithm": algorithm,
            "source": source,
        },
        **kw,
    )


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ThresholdParams(_Frozen):
    """Alg. 1, adaptive blob detection threshold."""

    n_markers: int = _param(
        12,
        symbol="n",
        unit="markers",
        algorithm="1",
        ge=1,
        le=64,
        meaning="Number of markers worn by the subject",
        source="Table I: application specific (12 in the experiments; sagittal-12 protocol)",
    )
    scan_window_frames: int = _param(
        3,
        symbol="b",
        unit="frames",
        algorithm="1",
        ge=1,
        le=30,
        meaning="Scan window length of the previous frames",
        source="Table I: 3 frames (heuristically)",
    )
    initial_threshold_ir: float = _param(
        16384.0,
        symbol="w",
        unit="IR counts",
        algorithm="1, 4",
        gt=0,
        le=65535,
        meaning="Initial blob detection threshold; set by scene calibration (Alg. 4)",
        source="Alg. 4 step 9; this default (a quarter of full scale, above skin and "
        "clothing at 1e2-1e4 counts) applies only without a calibration",
    )
    base_radius_px: float = _param(
        2.0,
        symbol="r_b",
        unit="px",
        algorithm="1, 4",
        gt=0,
        le=50,
        meaning="Blob base radius; mean calibration marker radius from Alg. 4",
        source="Alg. 4 step 16; this default applies only without a calibration",
    )
    max_iterations: int = _param(
        8,
        symbol="-",
        unit="iterations",
        algorithm="1",
        ge=1,
        le=100,
        meaning="Upper bound on Alg. 1's re-thresholding loop (steps 12-13)",
        source="not in the paper: a bound so that a frame can never loop forever",
    )
    soft_edge_centroids: bool = _param(
        True,
        symbol="-",
        unit="-",
        algorithm="2",
        meaning="Take each isolated blob's centroid over its soft edges (pixels above the "
        "floor threshold min(w, e_j)) instead of only the pixels above e_d",
        source="not in the paper: our sub-pixel refinement (docs/mocap.md); False is Alg. 2",
    )
    split_merged_blobs: bool = _param(
        True,
        symbol="-",
        unit="-",
        algorithm="2",
        meaning="While a frame has fewer than n blobs, cut in two the blobs that look like two "
        "merged markers (split_min_area_ratio, split_min_separation_px)",
        source="not in the paper: markers a few pixels apart merge into one blob "
        "(docs/mocap.md); False is Alg. 2",
    )
    split_min_area_ratio: float = _param(
        1.5,
        symbol="-",
        unit="-",
        algorithm="2",
        gt=1,
        meaning="A blob is split only if its pixel count is at least this times the frame's "
        "median blob pixel count",
        source="not in the paper: simulated sessions, single markers <= 1.25, merged pairs "
        "median 1.6",
    )
    split_min_separation_px: float = _param(
        2.0,
        symbol="-",
        unit="px",
        algorithm="2",
        gt=0,
        meaning="A blob is split only if its IR-weighted second moments imply two spots at "
        "least this far apart (2 sqrt(lambda_1 - lambda_2))",
        source="not in the paper: simulated sessions (single markers: 95 % below 2.2 px, "
        "merged pairs: median 3.8 px)",
    )
    split_track_gate_px: float = _param(
        1.5,
        symbol="-",
        unit="px",
        algorithm="2",
        gt=0,
        meaning="In the streaming API, a blob is split only if at least two marker tracks "
        "predict a marker within this distance of one of its pixels, or one slow track "
        "(split_blur_min_speed_px); no tracks yet: the shape alone decides",
        source="not in the paper: a single marker elongated by motion blur carries one "
        "track; 4 cached simulated sessions (docs/mocap.md)",
    )
    split_blur_min_speed_px: float = _param(
        5.0,
        symbol="-",
        unit="px/frame",
        algorithm="2",
        gt=0,
        meaning="A blob with a single track predicted into it is taken for that marker "
        "elongated by motion blur (not split) only if the track moves at least this fast",
        source="not in the paper: 4 cached simulated sessions, single-track splits: correct "
        "ones at 0.4-0.8 px/frame (one at 6.1), false ones at 8.6-14.3 (one at 1.8); 5 px/frame "
        "smears 1.8 px in the simulator's 12 ms exposure (docs/mocap.md)",
    )
    split_pair_min_area_ratio: float = _param(
        1.3,
        symbol="-",
        unit="-",
        algorithm="2",
        gt=1,
        meaning="In the streaming API, a blob with at least two steady marker tracks "
        "predicted into it (within split_track_gate_px, measured in the last two frames, "
        "slower than split_blur_min_speed_px) is split from this area ratio on (instead of "
        "split_min_area_ratio)",
        source="not in the paper: a heel-ankle pair 3.6 px apart on a foot nearer the camera "
        "than the frame's other markers has ratio 1.43; 4 cached simulated sessions: detection "
        "99.48 -> 99.64 %, false blobs 0.007 per frame both; any two tracks (not only steady "
        "ones) gave 99.66 % but motion_blur 2 false blobs 0.167 -> 0.258 per frame (steady: "
        "0.175) (bench/results/mocap.md: previous defaults)",
    )
    split_single_neighbour_px: float = _param(
        20.0,
        symbol="-",
        unit="px",
        algorithm="2",
        gt=0,
        meaning="In the streaming API, a blob with only one (slow) marker track predicted into "
        "it is split only if another track lies within this distance of one of its pixels: "
        "the markers that merge are a foot's, whose third marker is near",
        source="not in the paper: 16 rendered bench walks (bench_gait.py), single-track "
        "splits: 110 correct ones (heel-ankle, toe-ankle) with another track 1.5-14.2 px away, "
        "13 false ones (a knee marker cut in two) with the nearest other track 42-57 px away "
        "(docs/mocap.md)",
    )
    max_blobs: int = _param(
        64,
        symbol="-",
        unit="blobs",
        algorithm="1, 2",
        ge=1,
        meaning="More blobs than this in a frame is flagged TOO_MANY_BLOBS with no markers",
        source="not in the paper: a guard against glare and a wrong threshold",
    )


class LocateParams(_Frozen):
    """Alg. 3, depth recovery around the marker's depth hole."""

    max_min_width_mm: float = _param(
        50.0,
        symbol="W",
        unit="mm",
        algorithm="3",
        gt=0,
        meaning="Max-Min width of a depth layer",
        source="Table I: 50 mm (heuristically)",
    )
    recovery_resolution_px: float = _param(
        2.0,
        symbol="D_0",
        unit="px",
        algorithm="3",
        gt=0,
        meaning="Recovery resolution: margin around the marker region",
        source="Table I: 2 pixels (heuristically)",
    )
    depth_resolution_mm: float = _param(
        5.0,
        symbol="D_1",
        unit="mm",
        algorithm="3",
        gt=0,
        meaning="Depth histogram bin width (sensor accuracy)",
        source="Table I: 5 mm (heuristically)",
    )
    distance_resolution_px: float = _param(
        0.5,
        symbol="D_2",
        unit="px",
        algorithm="3",
        gt=0,
        meaning="Bin width of the histogram of pixel distance to the centroid (p, q)",
        source="Table I prints 0.5 mm; Alg. 3 step 22 histograms the distance to the image "
        "centroid (p, q), which is in pixels",
    )
    skin_to_centre_mm: float = _param(
        12.5,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=0,
        meaning="Distance from the skin under a marker to the sphere centre (marker radius "
        "plus base); the 3D centre is the skin point moved this far towards the camera",
        source="not in the paper: 25 mm spheres sitting on the skin (the simulator's "
        "default marker); 7 for 14 mm markers",
    )
    skin_curvature_mm: float = _param(
        6.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=0,
        le=50,
        meaning="How far the skin read around a facing marker's hole lies behind the skin "
        "under it (limbs are round); added to skin_to_centre_mm for facing markers",
        source="not in the paper: the valid pixels nearest a marker are ~25 mm from its "
        "centre, 5-9 mm behind on 45-65 mm limbs (docs/mocap.md, simulated sessions)",
    )
    silhouette_skin_sectors: int = _param(
        3,
        symbol="-",
        unit="sectors",
        algorithm="3",
        ge=0,
        le=8,
        meaning="A marker is on the silhouette when at most this many of the 8 angular "
        "sectors around it hold a pixel of its skin layer",
        source="not in the paper: markers on top of / behind a segment (SHO, HEEL), seen "
        "edge-on; simulated sessions: <= 3 skin sectors -> centre a median 23 (SHO) and "
        "24 (HEEL) mm behind the skin read (docs/mocap.md)",
    )
    edge_sectors: int = _param(
        3,
        symbol="-",
        unit="sectors",
        algorithm="3",
        ge=1,
        le=8,
        meaning="A marker that is not on the silhouette is at its segment's edge when at "
        "least this many of the 8 sectors around it see only background",
        source="not in the paper: heel markers seen obliquely (docs/mocap.md)",
    )
    silhouette_gap_mm: float = _param(
        80.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        gt=0,
        meaning="Background = valid depth this far beyond the marker's skin layer (whose "
        "width is W)",
        source="not in the paper",
    )
    silhouette_behind_mm: float = _param(
        22.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=-100,
        le=200,
        meaning="A silhouette marker's centre lies this far behind the skin seen next to it "
        "(the centre is across the viewing ray from its skin, about a segment's radius "
        "behind the segment's near side)",
        source="not in the paper: simulated sessions (SHO, HEEL), docs/mocap.md",
    )
    edge_behind_mm: float = _param(
        12.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=-100,
        le=200,
        meaning="An edge marker's centre lies this far behind the skin read around it",
        source="not in the paper: median over the edge markers of 4 simulated sessions "
        "(11.9 mm, 547 detections, 362 of them HEEL), docs/mocap.md",
    )
    depth_scale: float = _param(
        1.0,
        symbol="-",
        unit="-",
        algorithm="3",
        gt=0.5,
        lt=2.0,
        meaning="Systematic depth error of the sensor, depth = scale * z + bias: the recovered "
        "depth is corrected to z = (depth - bias) / scale before mapping to camera space",
        source="not in the paper: a depth calibration's result (Kinect v2 has cm-level "
        "systematic error, kinect-v2-facts §5); 1 = uncorrected",
    )
    depth_bias_mm: float = _param(
        0.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=-200,
        le=200,
        meaning="Systematic depth offset of the sensor (see depth_scale)",
        source="not in the paper: a depth calibration's result; 0 = uncorrected",
    )
    track_depth: bool = _param(
        True,
        symbol="-",
        unit="-",
        algorithm="3",
        meaning="In the streaming API, a blob matched to a track takes the depth layer "
        "nearest the track's last skin depth instead of the nearest to the camera (cluster "
        "mode normal only)",
        source="not in the paper: occluders passing over a marker (hand over the hip), "
        "docs/mocap.md",
    )
    track_gate_px: float = _param(
        10.0,
        symbol="-",
        unit="px",
        algorithm="3",
        gt=0,
        meaning="A blob continues a track if it lies this close to the track's predicted "
        "(constant-velocity) image position",
        source="not in the paper: a swinging foot moves up to ~16 px per frame at 3 m, "
        "~3 px from the constant-velocity prediction",
    )
    track_max_skip_mm: float = _param(
        400.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        gt=0,
        meaning="The track's layer may lie at most this far behind the nearest layer (an "
        "occluder is a body part in front of the marker, not the room behind it)",
        source="not in the paper: hand over hip ~100-200 mm, near over far shoulder "
        "~150-250 mm, the wall behind the subject >= 1 m (simulated sessions)",
    )
    track_start_skip_mm: float = _param(
        100.0,
        symbol="-",
        unit="mm",
        algorithm="3",
        ge=0,
        meaning="In the streaming API, a blob that starts a track (cluster mode normal) takes "
        "the most populated depth layer within this distance of the nearest layer instead of "
        "the nearest (0 = the nearest, Alg. 3)",
        source="not in the paper: a track started with the hand over the hip (arm 70-100 mm "
        "in front) kept the arm layer; the far shoulder's body lies >= 150 mm behind the near "
        "shoulder. 4 cached simulated sessions: 80 / 100 / 120 / 150 mm -> HIP > 50 mm 14.3 / "
        "10.7 / 10.7 / 10.2 % (18.5 % with 0), SHO 12.3 / 12.3 / 12.3 / 17.3 % "
        "(bench/results/mocap.md: previous defaults)",
    )
    track_max_missed_frames: int = _param(
        3,
        symbol="-",
        unit="frames",
        algorithm="3",
        ge=0,
        meaning="A track not matched for more frames than this is dropped",
        source="not in the paper",
    )


class CleaningParams(_Frozen):
    """Sec. III-A, Kalman tracking of interfering reflective objects (not in Table I)."""

    initial_frames: int = _param(
        0,
        symbol="-",
        unit="frames",
        algorithm="III-A",
        ge=0,
        meaning="Bright blobs in this many first frames of a recording are interferers, "
        "tracked and excluded (for recordings that start on an empty scene)",
        source="Sec. III-A: 'initial locations of interfering materials in the first frame'; "
        "0 because sessions start with the subject standing in view: the tracks are then "
        "seeded from the empty-scene frames of the scene calibration (docs/mocap.md)",
    )
    gate_px: float = _param(
        3.0,
        symbol="-",
        unit="px",
        algorithm="III-A",
        gt=0,
        meaning="Search radius around a track's prediction for its measurement",
        source="not in the paper: heuristic (interferers are static or slow)",
    )
    exclusion_margin_px: float = _param(
        2.0,
        symbol="-",
        unit="px",
        algorithm="III-A",
        ge=0,
        meaning="Margin added to a track's region radius for the excluded disc",
        source="not in the paper: heuristic, covers blur around the interferer",
    )
    process_noise_px: float = _param(
        0.5,
        symbol="q",
        unit="px/frame^2",
        algorithm="III-A",
        gt=0,
        meaning="Kalman white-noise acceleration (standard deviation per frame)",
        source="not in the paper: heuristic",
    )
    measurement_noise_px: float = _param(
        0.5,
        symbol="R",
        unit="px",
        algorithm="III-A",
        gt=0,
        meaning="Kalman measurement noise of a track's centroid (standard deviation)",
        source="not in the paper: heuristic",
    )
    min_area_fraction: float = _param(
        0.7,
        symbol="-",
        unit="fraction",
        algorithm="III-A",
        ge=0,
        le=1,
        meaning="A track's measurement with fewer bright pixels than this fraction of its "
        "first one is the object partly hidden by the subject: its biased centroid is not used",
        source="not in the paper: heuristic (simulated sessions, bench/bench_mocap.py)",
    )
    max_missed_frames: int = _param(
        90,
        symbol="-",
        unit="frames",
        algorithm="III-A",
        ge=0,
        meaning="A track unseen for longer is dropped (3 s at 30 fps covers occlusion by "
        "the subject walking past)",
        source="not in the paper: heuristic",
    )


class CalibrationParams(_Frozen):
    """Alg. 4, scene calibration."""

    n_calibration_markers: int = _param(
        4,
        symbol="C",
        unit="markers",
        algorithm="4",
        ge=3,
        le=8,
        meaning="Number of floor calibration markers",
        source="Table I: application specific (4 in the paper, Fig. 3)",
    )
    marker_radius_mm: float = _param(
        12.5,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        le=50,
        meaning="Radius of the floor calibration markers (their centres sit this far above "
        "the floor)",
        source="not in the paper: 25 mm spheres, the simulator's default",
    )
    rectangle_along_mm: float = _param(
        3000.0,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Known spacing of the floor markers along the walking line (long side)",
        source="not in the paper (Fig. 3 shows the rectangle): our protocol, docs/calibration.md",
    )
    rectangle_across_mm: float = _param(
        500.0,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Known spacing of the floor markers across the walking line (short side)",
        source="not in the paper (Fig. 3 shows the rectangle): our protocol, docs/calibration.md",
    )
    walking_line_length_mm: float = _param(
        4000.0,
        symbol="L",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Requested walking line length, centred on the markers; shortened to the "
        "part of the line inside the image",
        source="Sec. IV-A: 'an approximate 4m walking line' at 2.5-3 m and 0.8 m height",
    )
    motion_diff_ir: float = _param(
        200.0,
        symbol="-",
        unit="IR counts",
        algorithm="4",
        gt=0,
        meaning="Frame subtraction: a pixel moved if its IR changed by more than this "
        "between consecutive frames (steps 3-5)",
        source="not in the paper: above the sensor noise of a still room (docs/calibration.md)",
    )
    motion_min_pixels: int = _param(
        30,
        symbol="-",
        unit="pixels",
        algorithm="4",
        ge=1,
        meaning="A frame shows significant motion if a connected region of more pixels than "
        "this moved",
        source="not in the paper: a still room has isolated noise pixels above motion_diff_ir "
        "and a slowly drifting reflector a region of ~20 px; a hand placing a marker moves "
        "regions of 300-1700 px (simulator)",
    )
    stillness_frames: int = _param(
        3,
        symbol="-",
        unit="frames",
        algorithm="4",
        ge=1,
        meaning="Consecutive frames without significant motion before the scene is still",
        source="not in the paper: 0.1 s at 30 fps",
    )
    empty_scene_frames: int = _param(
        30,
        symbol="-",
        unit="frames",
        algorithm="4",
        ge=0,
        meaning="Frames of the empty room at the start of the calibration recording (before "
        "the first motion) whose bright blobs become the interferers and hot pixels that "
        "every session of the scene leaves out from its first frame (Sec. III-A)",
        source="not in the paper: Sec. III-A finds the interferers in a session's first "
        "frame, but a session starts with the subject in view; 1 s at 30 fps",
    )
    moved_object_gate_px: float = _param(
        15.0,
        symbol="-",
        unit="px",
        algorithm="4",
        gt=0,
        meaning="A blob that rose within this distance of one that fell, where no placed "
        "marker was, is a reflective object of the room that moved (Sec. III-A), not a new "
        "floor marker",
        source="not in the paper: an interferer drifting a few cm between still periods "
        "moves a few px at 3-4 m",
    )
    marker_rise_ir: float = _param(
        4096.0,
        symbol="-",
        unit="IR counts",
        algorithm="4",
        gt=0,
        meaning="Subtraction from the still background: a new marker's pixels rose by more "
        "than this (step 6); a marker whose pixels fell by more was removed",
        source="not in the paper: retro-reflectors saturate (65535), a room is below ~1e4",
    )
    edge_histogram_bin_octaves: float = _param(
        1.0,
        symbol="-",
        unit="octaves (log2 IR)",
        algorithm="4",
        gt=0,
        le=4,
        meaning="Bin width of the histogram of a marker blob's unsaturated edge pixels, "
        "on a log2 scale (step 9); w is the lower edge of the fullest bin",
        source="not in the paper: IR falls with distance squared, so bins are octaves; "
        "saturated pixels (65535) carry no edge level and are left out",
    )
    floor_window_px: float = _param(
        12.0,
        symbol="-",
        unit="px",
        algorithm="4",
        gt=0,
        meaning="Floor pixels within this distance of a marker's centroid are fitted with a "
        "local plane that gives the marker's 3D position",
        source="not in the paper: our floor-marker location (docs/calibration.md)",
    )
    floor_hole_margin_px: float = _param(
        3.0,
        symbol="-",
        unit="px",
        algorithm="4",
        ge=0,
        meaning="Pixels within the marker's region radius plus this are left out of the "
        "local floor fit (the marker's depth hole and its rim)",
        source="not in the paper: covers the hole growth around saturated pixels",
    )
    spacing_tolerance_mm: float = _param(
        100.0,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Largest difference between a measured side or diagonal of the marker "
        "rectangle and the known one before the markers must be replaced",
        source="not in the paper: above Kinect v2's uncalibrated error (a few cm)",
    )
    max_diagonal_gap_mm: float = _param(
        50.0,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Diagonal check (step 10): largest 3D distance between the two diagonals",
        source="not in the paper: a rectangle's diagonals meet (gap 0); depth noise",
    )
    pan_tolerance_deg: float = _param(
        3.0,
        symbol="-",
        unit="deg",
        algorithm="4",
        gt=0,
        meaning="Plane status: largest angle between the long side and the camera's x axis "
        "(in the floor plane) before Pan Left/Right",
        source="not in the paper: the sagittal view needs the line square to the camera",
    )
    tilt_tolerance_deg: float = _param(
        5.0,
        symbol="-",
        unit="deg",
        algorithm="4",
        gt=0,
        meaning="Plane status: largest camera pitch (optical axis to the floor plane) before "
        "Tilt Up/Down",
        source="Sec. IV-A: the camera plane perpendicular to the floor; a 5 deg margin",
    )
    centre_tolerance_mm: float = _param(
        150.0,
        symbol="-",
        unit="mm",
        algorithm="4",
        gt=0,
        meaning="Plane status: largest sideways offset of the rectangle's centre from the "
        "optical axis before Move Left/Right",
        source="not in the paper: a tenth of the half field of view at 3 m",
    )
    status_hold_frames: int = _param(
        3,
        symbol="-",
        unit="frames",
        algorithm="4",
        ge=1,
        meaning="Plane status: a new status is reported once it held for this many frames",
        source="not in the paper: no flicker in the guidance",
    )


class EventParams(_Frozen):
    """Alg. 6, inflection-point search on the heel's vertical trajectory."""

    level_resolution: float = _param(
        0.05,
        symbol="gamma",
        unit="fraction of range",
        algorithm="6",
        gt=0,
        lt=1,
        meaning="Quantisation step of the normalised heel height",
        source="Table I and Sec. IV-C: 0.05",
    )
    left_clip_rate: float = _param(
        0.33,
        symbol="xi",
        unit="fraction",
        algorithm="6",
        gt=0,
        lt=1,
        meaning="Range left clip rate",
        source="Table I: 0.03; the text of Sec. IV-C says 0.33; both tested, 0.33 kept (more "
        "accurate event timing on lab trials, docs/gait.md)",
    )
    right_clip_rate: float = _param(
        0.33,
        symbol="phi",
        unit="fraction",
        algorithm="6",
        gt=0,
        lt=1,
        meaning="Range right clip rate",
        source="Table I: 0.03; the text of Sec. IV-C says 0.33; both tested, 0.33 kept (more "
        "accurate event timing on lab trials, docs/gait.md)",
    )
    local_range_length: int = _param(
        3,
        symbol="tau",
        unit="samples",
        algorithm="6",
        ge=1,
        meaning="Local range length boundary",
        source="Table I: 3 (heuristically)",
    )
    max_foot_axis_deviation_deg: float = _param(
        35.0,
        symbol="-",
        unit="deg",
        algorithm="6 (rigid foot)",
        gt=0,
        lt=90,
        meaning="Largest angle between the horizontal HEEL-to-TOE direction and the normal of "
        "the given lateral axis for which the foot frame is projected onto that sagittal plane; "
        "beyond it (a turn, or a lateral axis from the pelvis velocity pointing along the walk) "
        "the axis is not the foot's pitch axis and the foot's own vertical plane is used",
        source="not in the paper: simulated walks (demo, seed 1) keep the HEEL-TOE direction "
        "within 29 deg of the true walking direction inside the passes (TOE marker on the 5th "
        "metatarsal head, toe-out); a margin of 6 deg",
    )
    max_rocker_offset_share: float = _param(
        0.5,
        symbol="-",
        unit="HEEL-TOE distance",
        algorithm="6 (rigid foot)",
        gt=0,
        meaning="Farthest a fitted heel or forefoot rocker point may lie from its marker (HEEL, "
        "TOE), as a share of the HEEL-TOE distance; a point farther off is no rocker (the "
        "windows it was fitted on were no rotation about a still point) and is refitted per "
        "foot, else the marker is used",
        source="not in the paper: the heel rocker lies within about 50 mm of a posterior heel "
        "marker and the forefoot rocker within about 60 mm of a TOE marker on the 5th "
        "metatarsal head (simulated walks: 25-55 mm and 15-35 mm); half a foot is a wide margin",
    )
    boundary_window_s: float = _param(
        0.25,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Samples within this of an Alg. 6 plateau boundary are fitted by the breakpoint "
        "regressions (event_method alg6_contact, alg6_foot)",
        source="not in the paper: about a third of a stance at 1 m/s",
    )
    heel_rise_mm: float = _param(
        8.0,
        symbol="-",
        unit="mm",
        algorithm="6 (refinement)",
        gt=0,
        meaning="First guess of heel rise (rigid-foot model): the HEEL marker first rises this "
        "much above its foot-flat level (150-300 ms after the strike)",
        source="not in the paper: above the 2 mm marker noise, below the heel's rise in the first "
        "50 ms",
    )
    toe_lift_speed_mm_s: float = _param(
        300.0,
        symbol="-",
        unit="mm/s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="First guess of toe off after a heel rise: the TOE marker (or forefoot point) "
        "first moves faster than this",
        source="not in the paper: the forefoot barely moves while the foot rolls about it, the "
        "swing foot moves at 1-4 m/s",
    )
    kink_swing_s: float = _param(
        0.08,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Rocker-point kink fit on the 100 Hz curve: swing-side window",
        source="not in the paper: docs/gait.md (issue #4 pass 4)",
    )
    kink_stance_s: float = _param(
        0.12,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Rocker-point kink fit on the 100 Hz curve: stance-side window",
        source="not in the paper: docs/gait.md (issue #4 pass 4)",
    )
    kink_degree: int = _param(
        2,
        symbol="-",
        unit="-",
        algorithm="6 (refinement)",
        ge=1,
        le=3,
        meaning="Rocker-point kink fit on the 100 Hz curve: polynomial degree of the swing side",
        source="not in the paper: docs/gait.md (issue #4 pass 4)",
    )
    kink_max_shift_s: float = _param(
        0.1,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="A kink refinement that moves an event by more than this is discarded",
        source="not in the paper: docs/gait.md (issue #4 pass 4)",
    )
    sample_kink_swing_s: float = _param(
        0.3,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Toe off re-timed on the measured (30 fps) samples: swing-side window (4+ samples "
        "per side)",
        source="not in the paper: docs/gait.md (issue #4 pass 5): exact without noise, where the "
        "resampled fit is off by up to 8 ms",
    )
    sample_kink_swing_share: float = _param(
        0.55,
        symbol="-",
        unit="swing time",
        algorithm="6 (refinement)",
        gt=0,
        le=1,
        meaning="Toe off on the measured samples: the swing-side window is at most this share "
        "of the foot's median swing time (telegait.gait.events.toe_off_window_s)",
        source="not in the paper: a cubic follows the toe's lift, not the swing's end. 16 "
        "rendered bench walks (2026-12-13), per-stride stance / swing error: without 0.76 / "
        "0.96 % normal, 1.17 / 2.00 % hemiparetic; 0.55: 0.75 / 0.95 and 1.03 / 1.71. A fixed "
        "0.2 s window did as well there but was noisier on long swings (2 mm noise: 14 ms "
        "median toe-off error against 10)",
    )
    sample_kink_stance_s: float = _param(
        0.3,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Toe off re-timed on the measured samples: stance-side window",
        source="not in the paper: docs/gait.md (issue #4 pass 5)",
    )
    sample_kink_degree: int = _param(
        3,
        symbol="-",
        unit="-",
        algorithm="6 (refinement)",
        ge=1,
        le=3,
        meaning="Toe off re-timed on the measured samples: polynomial degree of the swing side "
        "(the toe's lift is s(1-s)(3-2s)-like)",
        source="not in the paper: docs/gait.md (issue #4 pass 5)",
    )
    sample_kink_stance: Literal["still", "rolling", "either"] = _param(
        "either",
        symbol="-",
        unit="-",
        algorithm="6 (refinement)",
        meaning="Toe off re-timed on the measured samples: the kink's stance side stands still, "
        "rolls (a fitted constant velocity: the forefoot rolls over the metatarsal heads before "
        "it lifts), or either: rolling where its BIC is lower and it lies within "
        "sample_kink_rolling_max_shift_s of the still fit",
        source="not in the paper: 16 rendered bench walks (bench_gait.py, 2026-12-25): Table IV "
        "stance / swing 0.87 / 1.27 % still, 0.83 / 1.21 % rolling, 0.82 / 1.20 % either; "
        "paretic near toe offs +6.3 -> +3.6 ms; a lifting toe standing still before, 2 mm noise, "
        "30 lift-offs: median / max |error| 8.5 / 33 ms still, 10 / 50 rolling, 8.5 / 33 either "
        "(docs/gait.md)",
    )
    sample_kink_rolling_max_shift_s: float = _param(
        0.010,
        symbol="-",
        unit="s",
        algorithm="6 (refinement)",
        gt=0,
        meaning="Toe off on the measured samples, sample_kink_stance 'either': the rolling fit is "
        "kept only within this of the still one",
        source="not in the paper: a lifting toe standing still before, 2 mm noise: BIC alone "
        "took one rolling fit 50 ms early (of 30); 10 and 15 ms gave the same bench results "
        "(docs/gait.md)",
    )


class GaitParams(_Frozen):
    """Sec. IV-C trajectory analysis: gap filling, resampling, events, passes, stride quality.

    Not in Table I: the paper gives no values, so each ``source`` says where ours come from.
    """

    max_gap_s: float = _param(
        0.2,
        symbol="-",
        unit="s",
        algorithm="IV-C gaps",
        gt=0,
        meaning="Longest occlusion bridged by a Bezier curve; longer gaps are reported, not filled",
        source="not in the paper: about a third of a swing phase at normal cadence",
    )
    long_gap_frames: int = _param(
        4,
        symbol="-",
        unit="frames",
        algorithm="IV-C gaps",
        ge=2,
        meaning="Gaps of at least this many frames take the Bezier control points from 4 "
        "neighbours per end, shorter gaps from 2 (the paper's '2nd or 4th' Bezier)",
        source="not in the paper: our reading, docs/gait.md",
    )
    resample_rate_hz: float = _param(
        100.0,
        symbol="-",
        unit="Hz",
        algorithm="IV-C resample",
        gt=0,
        meaning="Rate the trajectories are resampled to before event detection",
        source="Sec. IV-C: 30 fps to 100 fps",
    )
    event_method: str = _param(
        "alg6_foot",
        symbol="-",
        unit="-",
        algorithm="6",
        pattern="^(alg6|alg6_contact|alg6_foot)$",
        meaning="Event timing: 'alg6' = crossing of the inflection level, 'alg6_contact' = "
        "Alg. 6 plateaus of the markers with floor-contact extrapolation, 'alg6_foot' = Alg. 6 "
        "on the heights of the foot's heel and forefoot rocker points (rigid foot model), "
        "re-timed at the kinks of their 3D trajectories",
        source="docs/gait.md: the most accurate of the three on simulated walks",
    )
    contact_band_mm: float = _param(
        30.0,
        symbol="-",
        unit="mm",
        algorithm="6",
        gt=0,
        meaning="Height band above a stance plateau fitted to time floor contact and lift-off",
        source="not in the paper: the last/first ~50 ms of swing at normal speed",
    )
    min_pass_speed_m_s: float = _param(
        0.15,
        symbol="-",
        unit="m/s",
        algorithm="IV-C passes",
        gt=0,
        meaning="Slowest smoothed pelvis speed counted as walking",
        source="not in the paper: below slow pathological gait (about 0.2-0.4 m/s)",
    )
    min_pass_duration_s: float = _param(
        1.0,
        symbol="-",
        unit="s",
        algorithm="IV-C passes",
        gt=0,
        meaning="Shortest walking pass",
        source="not in the paper: about one stride",
    )
    max_heading_change_deg: float = _param(
        30.0,
        symbol="-",
        unit="deg",
        algorithm="IV-C passes",
        gt=0,
        le=180,
        meaning="Largest deviation of the walking heading from the pass direction before the "
        "pass is cut (turn)",
        source="not in the paper",
    )
    exclude_end_strides: bool = _param(
        True,
        symbol="-",
        unit="-",
        algorithm="IV-C passes",
        meaning="Exclude the strides of gait initiation and termination in each pass: a stride "
        "before whose heel strike the other foot has no heel strike in the pass (the first step "
        "from standing), or after whose end the other foot neither lifts off nor strikes again "
        "in the pass (the closing step)",
        source="Sec. IV-C excludes the first and last stride of a pass (acceleration, "
        "deceleration); our reading per side, docs/gait.md",
    )
    min_stride_time_s: float = _param(
        0.5,
        symbol="-",
        unit="s",
        algorithm="IV-C strides",
        gt=0,
        meaning="Heel strikes of one foot closer than this are one contact (a heel plateau that "
        "broke up), not a stride: the first is kept",
        source="not in the paper: a stride of 0.5 s is a cadence of 240 steps/min",
    )
    min_swing_share: float = _param(
        0.1,
        symbol="-",
        unit="stride",
        algorithm="IV-C strides",
        gt=0,
        lt=1,
        meaning="A toe off closer than this share of the stride to the next heel strike is not "
        "the stride's toe off (the shortest swing)",
        source="not in the paper: swing is about 0.4 of the stride in normal gait, 0.2-0.3 on a "
        "paretic side",
    )
    min_stance_share: float = _param(
        0.4,
        symbol="-",
        unit="stride",
        algorithm="IV-C strides",
        gt=0,
        lt=1,
        meaning="Where the other foot's heel strike is missing in a stride, a toe off sooner "
        "than this share of the stride after the heel strike is not the stride's toe off (the "
        "foot is down until after the other one lands, near mid-stride)",
        source="not in the paper: stance is about 0.6 of the stride in normal gait and more "
        "than half in walking (double support); 0.55-0.65 on a paretic side after stroke. A "
        "hemiparetic bench walk took a mid-stance toe off at 0.32 (stance -43 %)",
    )
    step_share_min: float = _param(
        0.3,
        symbol="-",
        unit="stride",
        algorithm="IV-C strides",
        gt=0,
        lt=1,
        meaning="The other foot's strike that starts a step lies at least this share of the "
        "stride before the step's heel strike; nearer ones are spurious (no step length)",
        source="not in the paper: a step is about half the stride, 0.35-0.65 in hemiparetic gait; "
        "0.2 let a heel strike detected 0.3 s late at a pass start give a cadence of 247 (demo)",
    )
    step_share_max: float = _param(
        0.7,
        symbol="-",
        unit="stride",
        algorithm="IV-C strides",
        gt=0,
        lt=1,
        meaning="... and at most this share; a strike further back means one was missed",
        source="not in the paper: see step_share_min",
    )
    heel_still_mm_s: float = _param(
        150.0,
        symbol="-",
        unit="mm/s",
        algorithm="IV-C Fig. 6",
        gt=0,
        meaning="Heel samples slower than this along the direction of progression are the "
        "stable heel position's (Fig. 6) samples",
        source="not in the paper",
    )
    min_stride_quality: float = _param(
        0.5,
        symbol="-",
        unit="score 0-1",
        algorithm="IV-C quality",
        ge=0,
        le=1,
        meaning="Strides with a lower quality score are rejected with the reason",
        source="not in the paper: docs/gait.md, 'Stride quality'",
    )
    quality_filled_zero: float = _param(
        0.5,
        symbol="-",
        unit="share of samples",
        algorithm="IV-C quality",
        gt=0,
        le=1,
        meaning="The occlusion score falls linearly from 1 (no marker sample gap-filled) to 0 at "
        "this share of the stride's marker samples gap-filled",
        source="not in the paper: docs/gait.md, 'Stride quality'",
    )
    quality_cv_zero: float = _param(
        0.10,
        symbol="-",
        unit="coefficient of variation",
        algorithm="IV-C quality",
        gt=0,
        meaning="The marker-fit score falls linearly from 1 (rigid segment lengths) to 0 at this "
        "coefficient of variation of the thigh, shank or foot length over the stride",
        source="not in the paper: docs/gait.md, 'Stride quality'",
    )
    quality_angle_zero_deg: float = _param(
        20.0,
        symbol="-",
        unit="deg",
        algorithm="IV-C quality",
        gt=0,
        meaning="The straightness score falls linearly from 1 to 0 at this angle between the "
        "stride's heel displacement and the pass's direction of progression",
        source="not in the paper: docs/gait.md, 'Stride quality'",
    )
    min_strides_per_side: int = _param(
        4,
        symbol="-",
        unit="strides",
        algorithm="IV-C report",
        ge=1,
        meaning="Fewest accepted strides per side for session statistics to be reported as "
        "clinically sufficient",
        source="issue #4: clinical studies want at least 4 per side",
    )


class LabellingParams(_Frozen):
    """Sec. IV-B subject model and Alg. 5 marker labelling (the paper gives no values)."""

    static_min_frames: int = _param(
        10,
        symbol="-",
        unit="frames",
        algorithm="IV-B",
        ge=1,
        meaning="Fewest static-trial frames with the near side's six markers labelled for a "
        "subject model",
        source="not in the paper: a third of a second at 30 fps",
    )
    model_tolerance_mm: float = _param(
        35.0,
        symbol="-",
        unit="mm",
        algorithm="IV-B",
        gt=0,
        meaning="A session whose static-trial heights or segment lengths differ from the stored "
        "subject model by more than this is flagged as not fitting (misplaced markers)",
        source="not in the paper: about a marker diameter plus placement repeatability",
    )
    foot_excursion_max_mm: float = _param(
        80.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A foot marker's located depth within this of its plane counts towards the "
        "foot's excursion from it (circumduction in swing; telegait.gait.foot_planes); farther "
        "is another surface's depth",
        source="not in the paper: a hemiparetic circumduction of 40-60 mm; depths of the other "
        "leg 100-300 mm off",
    )
    foot_excursion_min_mm: float = _param(
        10.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A foot's swing excursion profile peaking below this is not applied (the foot "
        "keeps to its plane)",
        source="not in the paper: the normal bench feet's measured profiles peak at 1-3 mm "
        "(the located depths' bias), the hemiparetic ones at 40 mm",
    )
    foot_excursion_terms: int = _param(
        3,
        symbol="-",
        unit="-",
        algorithm="5",
        ge=1,
        meaning="Terms sin(k pi s), k = 1..n, of a foot's excursion profile over its swings "
        "(telegait.gait.foot_planes)",
        source="not in the paper: a circumduction is one smooth bump out and back",
    )
    foot_moving_speed_mm_s: float = _param(
        300.0,
        symbol="-",
        unit="mm/s",
        algorithm="5",
        gt=0,
        meaning="A foot is off the floor while all its seen markers move faster than this "
        "along the walking line (the TOE starts at toe off, the HEEL stops at heel strike)",
        source="not in the paper: stance markers move below 0.1 m/s except in heel rise",
    )
    foot_swing_speed_mm_s: float = _param(
        1000.0,
        symbol="-",
        unit="mm/s",
        algorithm="5",
        gt=0,
        meaning="A foot's run above foot_moving_speed_mm_s is a swing if its slowest marker "
        "exceeds this in it",
        source="not in the paper: a swinging foot moves at 2-4 times the walking speed",
    )
    foot_swing_frames: int = _param(
        4,
        symbol="-",
        unit="frames",
        algorithm="5",
        ge=2,
        meaning="Shortest swing (frames above foot_swing_speed_mm_s) given an excursion",
        source="not in the paper: a swing lasts 10-18 frames at 30 fps",
    )
    plane_tolerance_mm: float = _param(
        2.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A labelled marker whose located depth is further than this from its sagittal "
        "plane (body mid-plane +- the label's lateral offset) is put where its viewing ray "
        "meets that plane",
        source="not in the paper: the located depth of a marker (Alg. 3 on the skin beside "
        "its hole) scatters by more than its plane does, and far-side markers seen past the "
        "body get the nearer surface's depth (150-300 mm off). 16 rendered bench walks "
        "(bench_gait.py), planes as a 1 s running median: tolerance 60 / 20 / 10 mm stance "
        "error 5.24 / 2.27 / 1.76 %, swing 8.37 / 3.32 / 2.79 %. Planes as a line per pass "
        "re-centred on the walk (2026-12-13): 10 / 1 mm stance 3.24 / 3.31 % on the 8 "
        "hemiparetic walks, 1.47 / 0.83 % on the 8 normal ones (5 / 2 mm: 1.08 / 0.88); "
        "with per-side lateral offsets at 2 mm, 2.44 and 0.90 %",
    )
    none_cost: float = _param(
        9.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="Cost of leaving a detection unlabelled (a false blob)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    side_sd_track_mm: float = _param(
        35.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="Spread of a tracklet's median depth about its side's plane, for the side evidence",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    side_sd_frame_mm: float = _param(
        70.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="Spread of one frame's depth about its side's plane (a detection without a "
        "tracklet)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    side_cap: float = _param(
        16.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="Most a side's depth evidence can cost",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    far_near_cap: float = _param(
        4.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="Most naming far a detection whose depth is near can cost (a far marker seen past "
        "the body gets the nearer surface's depth)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    near_far_cap: float = _param(
        8.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="Most naming near a detection whose depth is far can cost; below none_cost, so "
        "such a marker is labelled rather than dropped",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    near_far_foot_cap: float = _param(
        2.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="near_far_cap for the foot markers: a near heel read on the floor behind it "
        "(a depth track on the floor layer, 120-280 mm deep) is still the near heel where the "
        "rigid foot says so",
        source="not in the paper: 16 rendered bench walks (bench_gait.py, 2026-12-13): in-pass "
        "frames fully labelled 96.4 / 97.4 / 97.7 % with 8 / 4 / 2 (2 on the upper markers "
        "too swapped a walk's shoulders)",
    )
    far_far_foot_cap: float = _param(
        8.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        gt=0,
        meaning="Most naming far a foot detection whose depth is farther than its plane can "
        "cost; below none_cost, so such a marker is labelled rather than dropped",
        source="not in the paper: a far heel's depth track follows the floor behind it in "
        "swing (150-400 mm deep). 16 rendered bench walks (bench_gait.py, 2026-12-13): in-pass "
        "frames fully labelled 97.7 / 98.6 / 98.5 % at 16 (side_cap) / 4 / 8; Table IV "
        "stance / swing 0.87 / 1.30, 0.93 / 1.37, 0.85 / 1.27 %",
    )
    near_foot_missing_cost: float = _param(
        2.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost of each of the near foot's ANKLE, HEEL and TOE a frame's labelling leaves "
        "unnamed (the near foot shows all three; a frame without a detection for one pays it "
        "whatever it chooses)",
        source="not in the paper: 16 rendered bench walks (bench_gait.py, 2026-12-13): in-pass "
        "frames fully labelled 98.7 / 98.9 / 99.1 / 99.1 % at 0 / 1 / 2 / 4 (hemiparetic s7: a "
        "near heel read behind its plane named the far heel, the standing far heel left out); "
        "Table IV swing 1.27 -> 1.36 % at 2, from the heel-strike offset of s7 (docs/gait.md)",
    )
    foot_pair_sd_mm: float = _param(
        15.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="Spread of a foot pair's distance (ANKLE-HEEL, ANKLE-TOE, HEEL-TOE) about the "
        "subject model's",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    foot_order_margin_mm: float = _param(
        15.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        ge=0,
        meaning="How far a foot marker may lie out of the HEEL-ANKLE-TOE order along the "
        "direction of progression before it costs foot_order_cost",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    foot_order_cost: float = _param(
        20.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost of a foot marker out of order, above its swing height or an ANKLE below its "
        "standing height",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    short_track_cost: float = _param(
        2.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost of naming a one-frame tracklet (false blobs are)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    upper_short_factor: float = _param(
        4.0,
        symbol="-",
        unit="-",
        algorithm="5",
        ge=0,
        meaning="short_track_cost is this many times higher for SHO, HIP and KNEE, which are "
        "always tracked; below none_cost / short_track_cost, so a lone upper detection where "
        "its marker should be is labelled",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md); 5 -> 4 on "
        "2026-12-13: at 5 (10 > none_cost 9) a near hip back from under the hand for two "
        "frames, each its own tracklet, was left out; 16 rendered bench walks 99.1 -> 99.2 % "
        "of in-pass frames, Table IV unchanged",
    )
    tracklet_vote_cost: float = _param(
        8.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost, at a full vote, of departing from a tracklet's voted label in the second "
        "solution",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    far_lateral_cost: float = _param(
        6.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost of naming a detection far HIP, KNEE, ANKLE or TOE: lateral markers face "
        "away from the camera on the far side, hidden by their own segment",
        source="not in the paper: never visible inside the simulator's passes; truth harness "
        "0.983 -> 1.000 of frames correct (docs/labelling.md)",
    )
    far_alone_cost: float = _param(
        6.0,
        symbol="-",
        unit="cost",
        algorithm="5",
        ge=0,
        meaning="Cost of naming far the lone detection of the SHO, HIP or KNEE band (the near "
        "ones are seen in nearly every frame)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    upper_along_mm: float = _param(
        350.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A SHO or HIP candidate lies at most this far from the trunk along the line",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    knee_along_mm: float = _param(
        700.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A KNEE candidate lies at most this far from the trunk along the line",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    foot_along_mm: float = _param(
        1000.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A foot candidate lies at most this far from the trunk along the line",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    foot_rise_mm: float = _param(
        300.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A foot marker higher than this above its standing height costs foot_order_cost "
        "(swing clearance is lower)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    ankle_sink_mm: float = _param(
        25.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="An ANKLE lower than this below its standing height costs foot_order_cost (it "
        "never goes lower; the heel dips ~15 mm at heel strike)",
        source="not in the paper: truth detections with the far foot reduced to its heel, 48 % -> "
        "2.5 % of heel frames named ANKLE (docs/labelling.md)",
    )
    moving_share: float = _param(
        0.3,
        symbol="-",
        unit="-",
        algorithm="5",
        gt=0,
        lt=1,
        meaning="A frame is walking when the trunk moves faster than this share of its "
        "90th-percentile speed (and 150 mm/s)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    min_pass_s: float = _param(
        1.0,
        symbol="-",
        unit="s",
        algorithm="5",
        gt=0,
        meaning="Shortest run of walking frames in one direction that is a pass; also the fewest "
        "frames (as time) a walk-measured lateral offset needs",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    sway_s: float = _param(
        0.3,
        symbol="-",
        unit="s",
        algorithm="5",
        gt=0,
        meaning="Window of the running median by which the mid-plane follows the trunk's sway "
        "(SHO, HIP, KNEE)",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    rotation_mm: float = _param(
        20.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="The trunk has turned once the near shoulder's depth has changed by this much",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    shoulder_lost_mm: float = _param(
        150.0,
        symbol="-",
        unit="mm",
        algorithm="5",
        gt=0,
        meaning="A jump of the near shoulder's depth of this much is the shoulder lost (the far "
        "one is ~450 mm behind), not a rotation",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    closing_step_s: float = _param(
        0.6,
        symbol="-",
        unit="s",
        algorithm="5",
        gt=0,
        meaning="After a pass (or before the next) the facing is kept this long through a lost "
        "near shoulder: the closing (opening) step",
        source="not in the paper: hand-set on simulated walks (docs/labelling.md)",
    )
    blob_size_window_frames: int = _param(
        5,
        symbol="-",
        unit="frames",
        algorithm="5",
        ge=1,
        meaning="A labelled blob's pixel count is compared with the median of its label's blobs "
        "in the frames up to this many before and after (telegait.gait.blob_size)",
        source="not in the paper: merged heel-ankle blobs last 2-5 frames (16 rendered bench "
        "walks, docs/labelling.md)",
    )
    merged_area_ratio: float = _param(
        1.8,
        symbol="-",
        unit="-",
        algorithm="5",
        gt=1,
        meaning="A labelled blob with at least this times its label's usual pixel count "
        "(blob_size_window_frames) and merged_min_extra_px more is two markers merged: its label "
        "is dropped",
        source="not in the paper: two merged markers have about twice one's pixels; 16 rendered "
        "bench walks: merged blobs 1.83-2.65, correctly labelled single markers above 1.8: 8 of "
        "103532 (docs/labelling.md)",
    )
    merged_min_extra_px: float = _param(
        8.0,
        symbol="-",
        unit="px",
        algorithm="5",
        ge=0,
        meaning="A merged blob (merged_area_ratio) has at least this many pixels more than its "
        "label's usual count",
        source="not in the paper: far shoulders' blobs of 2-4 px double from one frame to the next",
    )
    fragment_area_ratio: float = _param(
        0.3,
        symbol="-",
        unit="-",
        algorithm="5",
        ge=0,
        lt=1,
        meaning="A labelled blob with at most this times its label's usual pixel count "
        "(blob_size_window_frames) is the fragment of a marker all but hidden: its label is "
        "dropped",
        source="not in the paper: 16 rendered bench walks: of the labels at or below 0.3, 406 "
        "on markers less than half in view, 33 on no marker within 3 px (far heels' rims), 2 on "
        "markers in view (docs/labelling.md)",
    )


class PipelineParams(_Frozen):
    """All parameters of the pipeline, grouped by algorithm."""

    threshold: ThresholdParams = ThresholdParams()
    locate: LocateParams = LocateParams()
    cleaning: CleaningParams = CleaningParams()
    calibration: CalibrationParams = CalibrationParams()
    events: EventParams = EventParams()
    gait: GaitParams = GaitParams()
    labelling: LabellingParams = LabellingParams()


def table_rows(params: PipelineParams | None = None) -> list[dict[str, Any]]:
    """Table I as rows (symbol, value, unit, algorithm, meaning, source), for docs and reports."""
    params = params or PipelineParams()
    rows = []
    for group_name in PipelineParams.model_fields:
        group = getattr(params, group_name)
        for name, field in type(group).model_fields.items():
            extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
            rows.append(
                {
                    "name": f"{group_name}.{name}",
                    "value": getattr(group, name),
                    "meaning": field.description,
                    **extra,
                }
            )
    return rows
