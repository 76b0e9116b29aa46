"""The whole product path on rendered sessions (issue #4): native recording -> GaitReport.

    python bench/bench_gait.py [--walks N] [--quick] [--no-speed] [--out bench/results/gait.md]

Measured on the shared 2-core machine (load 4-7): 12 min for the 16 walks once the 18
recordings (21225 frames, 6-8 passes per walk) are cached, plus the speed part; rendering them
the first time took 4-13 min per session there with up to three renderers in parallel (1.5 s
per second of session on a quiet machine: about 18 min in all).

Each walk is a simulated session rendered as a real recording (``telegait.simulate``, default
realism, a reflective interferer on the back wall) and written as a native ``.tgr`` file; the
scene comes from a rendered calibration recording through Alg. 4 (``calibrate_scene``) and the
subject model from the session's own static trial. ``analyse_session(recording, scene)`` (what
``analyse`` returns the report of) runs on the opened ``.tgr``. Against the simulator's truth:
Table IV (% error of the accepted strides), heel-strike / toe-off timing, angle RMSE per walk,
the labelling share and accepted strides per side. Then the speed of a 30 s session on one
core in a child process, by stage, with its peak RSS.

Rendered recordings are cached in ``bench/cache/gait/`` (gitignored) under a hash of their
configuration: the first run renders (about 1.5 s per second of session), later runs do not.
``python bench/bench_gait.py --render-only --jobs 2`` fills the cache with two renderers (about
10 min on a 2-core machine of 2026-12-13).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import contextlib  # noqa: E402
import datetime  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from telegait.gait.analyse import prepare_trajectories  # noqa: E402
from telegait.gait.calibration import calibrate_scene  # noqa: E402
from telegait.gait.kinematics import sagittal_angles_deg  # noqa: E402
from telegait.gait.labelling_eval import label_errors, match_detections, merged_markers  # noqa: E402
from telegait.gait.model import MARKER_NAMES, near_side  # noqa: E402
from telegait.gait.pipeline import analyse_session, scene_ground  # noqa: E402
from telegait.params import PipelineParams  # noqa: E402
from telegait.recording import RecordingWriter, open_recording  # noqa: E402
from telegait.simulate import (  # noqa: E402
    RENDER_VERSION,
    CalibrationConfig,
    GaitConfig,
    SessionConfig,
    SubjectConfig,
    simulate_calibration,
    simulate_session,
)
from telegait.simulate.config import SceneConfig  # noqa: E402
from telegait.simulate.truth import CalibrationTruth, SessionTruth  # noqa: E402

cv2.setNumThreads(1)

ROOT = Path(__file__).parent
CACHE = ROOT / "cache" / "gait"
OUT = ROOT / "results" / "gait.md"
PAPER = {"step": 0.98, "stride": 1.08, "stance": 1.73, "swing": 1.09}  # Table IV, %
SCENE = SceneConfig(interferer=True)
CALIBRATION = CalibrationConfig(seed=100, scene=SCENE)
# (gait, seed, speed m/s, cadence steps/min, height mm, passes, first direction)
WALKS = [
    (gait, seed, speed, cadence, height, n_passes, direction)
    for gait in ("normal", "hemiparetic")
    for seed, speed, cadence, height, n_passes, direction in [
        (1, 1.0, 105, 1700, 6, 1),
        (2, 1.1, 110, 1750, 7, -1),
        (3, 0.9, 100, 1650, 6, -1),
        (4, 1.2, 115, 1800, 8, 1),
        (5, 0.8, 95, 1600, 6, 1),
        (6, 1.05, 108, 1720, 7, -1),
        (7, 0.7, 92, 1560, 6, -1),
        (8, 1.3, 118, 1850, 8, 1),
    ]
]
SPEED_REPEATS = 3
SPEED_SESSION = SessionConfig(seed=11, n_passes=5, end_stand_s=1.0, scene=SCENE)


def session_config(gait, seed, speed, cadence, height, n_passes, direction) -> SessionConfig:
    return SessionConfig(
        seed=seed,
        gait=gait,
        n_passes=n_passes,
        first_direction=direction,
        walking=GaitConfig(speed_m_s=speed, cadence_steps_min=cadence),
        subject=SubjectConfig(height_mm=height),
        scene=SCENE,
    )


def cached(config: SessionConfig | CalibrationConfig) -> Path:
    """The rendered recording of ``config`` (rendered into the cache on first use; keyed on
    the configuration and the simulator's ``RENDER_VERSION``)."""
    kind = "session" if isinstance(config, SessionConfig) else "calibration"
    text = f"{kind}:{config.model_dump_json()}:render {RENDER_VERSION}"
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = CACHE / f"{kind}-{key}.tgr"
    while not path.exists() and _rendering_elsewhere(path):
        time.sleep(5.0)
    if path.exists():
        return path
    CACHE.mkdir(parents=True, exist_ok=True)
    sim = simulate_session(config) if kind == "session" else simulate_calibration(config)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")  # renderers in parallel do not clash
    t0 = time.perf_counter()
    with RecordingWriter(tmp, sim.header) as w:
        for frame in sim.frames():
            w.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
    sim.truth.save(truth_path(path))
    tmp.rename(path)
    print(f"rendered {path.name}: {sim.n_frames} frames in {time.perf_counter() - t0:.0f} s")
    return path


def _rendering_elsewhere(path: Path) -> bool:
    """Whether a live process is rendering ``path`` (its ``<stem>.<pid>.tmp`` exists)."""
    for tmp in path.parent.glob(f"{path.stem}.*.tmp"):
        pid = int(tmp.suffixes[-2][1:])
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        return True
    return False


def truth_path(path: Path) -> Path:
    return path.with_name(path.stem + ".truth.npz")


def load_truth(path: Path):
    kind = SessionTruth if path.name.startswith("session") else CalibrationTruth
    return kind.load(truth_path(path))


def render_all(n_walks: int, jobs: int = 1) -> None:
    """Fill the cache: the calibration, ``n_walks`` walks and the speed session, rendered by
    ``jobs`` processes (each renders whole recordings; about 1 min each on one core)."""
    configs = [CALIBRATION, *(session_config(*w) for w in WALKS[:n_walks]), SPEED_SESSION]
    if jobs <= 1:
        for config in configs:
            cached(config)
        return
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(jobs) as pool:
        list(pool.map(cached, configs))


MISSED = ("in a reported stride", "steady part, no stride there", "pass end")


def event_errors_ms(est, true, passes, strides, steady) -> tuple[list[float], dict[str, int]]:
    """Signed errors (ms) of the nearest estimate of each true event inside a pass (within
    200 ms), and the true events with none (missed) by where they are (:data:`MISSED`):
    inside one of this side's reported strides (``strides``: (HS, next HS) s, 100 ms margin),
    a failure of the events; else in the steady part of its pass (``steady``: (first, last)
    steady true heel strike per pass), where no stride was reported; else at a pass end (the
    truth's gait initiation and termination steps), which the report leaves out by design
    (a stride needs both its heel strikes, and the first and last stride are excluded)."""
    err, missed = [], dict.fromkeys(MISSED, 0)
    for t in true:
        if not in_passes(t, passes):
            continue
        e = 1000.0 * (est[np.argmin(np.abs(est - t))] - t) if est.size else np.inf
        if abs(e) < 200.0:
            err.append(e)
        elif any(a - 0.1 <= t <= b + 0.1 for a, b in strides):
            missed[MISSED[0]] += 1
        elif any(a <= t <= b for a, b in steady):
            missed[MISSED[1]] += 1
        else:
            missed[MISSED[2]] += 1
    return err, missed


def steady_parts(truth) -> list[tuple[float, float]]:
    """Per truth pass, its first and last steady heel strike (either side), s."""
    out = []
    for a, b, _ in truth.passes:
        hs = [t for t, _, _, steady in truth.steps if steady and a <= t <= b]
        if hs:
            out.append((min(hs), max(hs)))
    return out


def steady_strides(truth) -> dict[str, int]:
    """Per side, the truth's strides between two steady heel strikes of one pass: the most
    a report can accept once each pass's first and last strides are left out (as the
    truth's gait initiation and termination steps are)."""
    out = {}
    for side in "RL":
        n = 0
        for a, b, _ in truth.passes:
            hs = [t for t, s, _, steady in truth.steps if steady and s == side and a <= t <= b]
            n += max(len(hs) - 1, 0)
        out[side] = n
    return out


def calibrate(path: Path):
    with open_recording(path) as rec:
        return calibrate_scene(rec.iter_frames(), rec.header.camera_model(), PipelineParams())


def true_stride(stride, truth):
    """The truth's row (start s, ..., stride length, stance s, swing s) of the side's stride
    starting within 100 ms of the report's ``stride``, or None."""
    rows = np.asarray(truth.strides[stride.side])
    i = int(np.argmin(np.abs(rows[:, 0] - stride.heel_strike_s)))
    return rows[i] if abs(rows[i, 0] - stride.heel_strike_s) <= 0.1 else None


def table_iv(report, truth) -> dict[str, list[float]]:
    """Per accepted stride, % error of step and stride length, stance and swing vs truth."""
    pe: dict[str, list[float]] = {k: [] for k in PAPER}
    for st in report.strides:
        row = true_stride(st, truth) if st.accepted else None
        if row is None:
            continue
        for k, col, key in ((("stride", 2, "stride_length_mm")), ("stance", 3, "stance_s"),
                            ("swing", 4, "swing_s")):  # fmt: skip
            v = st.values.get(key)
            if v is not None:
                pe[k].append(100.0 * abs(v - row[col]) / row[col])
        step = [x for x in truth.steps if x[1] == st.side and abs(x[0] - st.heel_strike_s) < 0.1]
        if step and st.values.get("step_length_mm") is not None:
            pe["step"].append(100.0 * abs(st.values["step_length_mm"] - step[0][2]) / step[0][2])
    return pe


def stride_errors(report, truth, scene, paretic_side: str | None) -> list[dict]:
    """Per accepted stride matched to the truth (as :func:`table_iv`): the foot ("normal",
    "paretic", "non-paretic"), its view in the pass ("near" / "far" side of the camera), the
    signed errors (ms) of its heel strike, toe off and next heel strike, and its stance and
    swing % errors: where Table IV's stance and swing errors come from."""
    ground, _ = scene_ground(scene)
    out = []
    for st in report.strides:
        ok = st.accepted and st.values.get("stance_s") is not None
        row = true_stride(st, truth) if ok else None
        if row is None:
            continue
        hs, stance, swing = row[0], row[3], row[4]
        d = next((p[2] for p in truth.passes if p[0] <= hs <= p[1]), 0)
        if not d:
            continue
        near = near_side(ground, 0.0 if d > 0 else np.pi)
        foot = "normal" if paretic_side is None else (
            "paretic" if st.side == paretic_side else "non-paretic")  # fmt: skip
        out.append({
            "foot": foot,
            "view": "near" if st.side == near else "far",
            "hs_ms": 1000.0 * (st.heel_strike_s - hs),
            "to_ms": 1000.0 * (st.heel_strike_s + st.values["stance_s"] - hs - stance),
            "next_hs_ms": 1000.0 * (st.next_heel_strike_s - hs - stance - swing),
            "stance": 100.0 * abs(st.values["stance_s"] - stance) / stance,
            "swing": 100.0 * abs(st.values["swing_s"] - swing) / swing,
        })  # fmt: skip
    return out


def angle_rmse(result, truth, params: PipelineParams) -> dict[str, float]:
    """RMSE of hip, knee, ankle angles (both sides) inside the report's used passes vs truth."""
    sq: dict[str, list[float]] = {j: [] for j in ("hip", "knee", "ankle")}
    if result.trajectories is None:
        return {j: np.nan for j in sq}
    tr, _ = prepare_trajectories(result.trajectories, params.gait)
    t_true = np.asarray(truth.angles_t_s)
    for p in result.report.passes:
        if not p.used:
            continue
        sel = (tr.t_s >= p.start_s) & (tr.t_s <= p.end_s)
        for s in "RL":
            for a, v in sagittal_angles_deg(tr, s, np.asarray(p.direction)).items():
                ref = np.interp(tr.t_s[sel], t_true, np.asarray(truth.angles_deg[f"{s}_{a}"]))
                d = v[sel] - ref
                sq[a.split("_")[0]] += d[np.isfinite(d)].tolist()
    return {j: float(np.sqrt(np.mean(np.square(v)))) if v else np.nan for j, v in sq.items()}


def in_passes(t_s: float, passes) -> bool:
    return any(a <= t_s <= b for a, b, _ in passes)


def labelling(result, truth, scene) -> dict:
    """Frames inside the truth passes whose every visible detected marker has its label."""
    out = {"frames": 0, "correct": 0, "correct_but_merged": 0, "causes": {}}
    if result.labels is None:
        return out
    ground, _ = scene_ground(scene)
    names = tuple(MARKER_NAMES)
    t_idx = {n: i for i, n in enumerate(truth.marker_names)}
    order = np.array([t_idx[n] for n in names])
    for i, det in enumerate(result.walk_markers):
        g = det.index
        if not in_passes(det.timestamp_us * 1e-6, truth.passes):
            continue
        frac = np.asarray(truth.marker_visible_fraction[g])[order]
        ids = match_detections(det.uv_px, np.asarray(truth.marker_uv_px[g])[order], 3.0, frac)
        required = np.asarray(truth.marker_visible[g])[order] & np.isin(np.arange(len(names)), ids)
        merged = merged_markers(det.uv_px, np.asarray(truth.marker_uv_px[g])[order], ids)
        errs = label_errors(result.labels.index[i], ids, required, names, merged)
        out["frames"] += 1
        out["correct"] += not errs
        out["correct_but_merged"] += all(c == "merged blob" for _, c in errs)
        d = int(result.labels.direction[i])
        near = near_side(ground, 0.0 if d >= 0 else np.pi) if d else None
        for name, cause in errs:
            side = "turn" if near is None else ("near" if name[0] == near else "far")
            key = (f"{side} {name[2:]}", cause)
            out["causes"][key] = out["causes"].get(key, 0) + 1
    return out


def position_errors(result, truth, scene) -> dict[str, list[float]]:
    """3D error (mm) of every labelled marker position in the in-pass frames, by marker and
    near / far side of the pass: the labelled trajectories (before gap filling) against the
    true sphere centres. A wrong label counts with its wrong position."""
    out: dict[str, list[float]] = {}
    if result.trajectories is None or result.labels is None:
        return out
    ground, _ = scene_ground(scene)
    t_idx = {n: i for i, n in enumerate(truth.marker_names)}
    order = np.array([t_idx[n] for n in result.trajectories.marker_names])
    xyz = result.trajectories.xyz_mm
    for i, det in enumerate(result.walk_markers):
        d = int(result.labels.direction[i])
        if not d or not in_passes(det.timestamp_us * 1e-6, truth.passes):
            continue
        near = near_side(ground, 0.0 if d > 0 else np.pi)
        err = np.linalg.norm(xyz[i] - np.asarray(truth.marker_xyz_mm[det.index])[order], axis=1)
        for name, e in zip(result.trajectories.marker_names, err, strict=True):
            if np.isfinite(e):
                side = "near" if name[0] == near else "far"
                out.setdefault(f"{side} {name[2:]}", []).append(float(e))
    return out


def run_walk(path: Path, scene, paretic_side: str | None = None) -> dict:
    truth = load_truth(path)
    params = PipelineParams()
    with open_recording(path) as rec:
        result = analyse_session(rec, scene)
    rep = result.report
    res: dict = {"status": rep.status, "reasons": rep.reasons, "hs": [], "to": []}
    res["missed"] = {k: {"hs": 0, "to": 0} for k in MISSED}
    res["n_true"] = {"hs": 0, "to": 0}
    steady = steady_parts(truth)
    for s in "RL":
        side = rep.sides.get(s)
        strides = [(st.heel_strike_s, st.next_heel_strike_s) for st in rep.strides if st.side == s]
        for key, true in (("hs", truth.heel_strike_s[s]), ("to", truth.toe_off_s[s])):
            est = np.asarray(getattr(side, f"{'heel_strike' if key == 'hs' else 'toe_off'}_s")
                             if side else [])  # fmt: skip
            e, m = event_errors_ms(est, np.asarray(true), truth.passes, strides, steady)
            res[key] += e
            for k, v in m.items():
                res["missed"][k][key] += v
            res["n_true"][key] += len(e) + sum(m.values())
    res["pe"] = table_iv(rep, truth)
    res["strides"] = stride_errors(rep, truth, scene, paretic_side)
    res["n_acc"] = {s: sum(st.accepted and st.side == s for st in rep.strides) for s in "RL"}
    res["n_steady"] = steady_strides(truth)
    res["rmse"] = angle_rmse(result, truth, params)
    res["labelling"] = labelling(result, truth, scene)
    res["position_mm"] = position_errors(result, truth, scene)
    return res


class _Timed:
    """A recording whose frame iterator adds the time spent decoding to ``seconds``."""

    def __init__(self, rec, totals: dict[str, list[float]]) -> None:
        self.rec, self.header, self.totals = rec, rec.header, totals

    def iter_frames(self):
        it = self.rec.iter_frames()
        while True:
            with _clock(self.totals, "decode (native recording)"):
                frame = next(it, None)
            if frame is None:
                return
            yield frame


@contextlib.contextmanager
def _clock(totals: dict[str, list[float]], stage: str):
    """Adds [wall s, CPU s] of the block to ``totals[stage]``."""
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        yield
    finally:
        acc = totals.setdefault(stage, [0.0, 0.0])
        acc[0] += time.perf_counter() - w0
        acc[1] += time.process_time() - c0


def _wrap(module, name: str, totals: dict[str, list[float]], stage: str) -> None:
    inner = getattr(module, name)

    def timed(*args, **kwargs):
        with _clock(totals, stage):
            return inner(*args, **kwargs)

    setattr(module, name, timed)


def peak_rss_mb() -> float:
    """This process's peak resident memory, MB: ``VmHWM`` of its own address space. Not
    ``ru_maxrss``, which Linux carries across ``exec``: a child started by this (large) bench
    process reported the bench's RSS as its own (289 MB right after its imports)."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def speed_child(path: str, scene_json: str) -> None:
    """In a fresh process on one core: analyse ``SPEED_REPEATS`` times, each after decoding
    alone (the baseline), keeping the fastest of each (total, peak RSS); then once by stage.

    Wall and CPU time (``time.process_time``) are both kept: on a shared machine the CPU
    time is the better estimate of the time on a quiet core.
    """
    import telegait.gait.pipeline as pl
    from telegait.gait.calibration import SceneCalibration
    from telegait.mocap.pipeline import MarkerStream

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    scene = SceneCalibration.load(Path(scene_json))
    rss_imports = peak_rss_mb()
    runs: dict[str, list[list[float]]] = {"decode only": [], "analyse": []}
    rss0 = None
    for _ in range(SPEED_REPEATS):
        one: dict[str, list[float]] = {}
        with open_recording(path) as rec, _clock(one, "decode only"):  # the floor
            n = sum(1 for _ in rec.iter_frames())
        rss0 = rss0 or peak_rss_mb()
        with open_recording(path) as rec, _clock(one, "analyse"):
            report = pl.analyse(rec, scene)
        for k, v in runs.items():
            v.append(one[k])
    # the fastest run (CPU time) of each: the best estimate of a quiet core on a shared machine
    base = {k: min(v, key=lambda x: x[1]) for k, v in runs.items()}
    rss = peak_rss_mb()
    stages: dict[str, list[float]] = {}
    _wrap(MarkerStream, "push", stages, "capture (cleaning, Algs. 1-3)")
    _wrap(pl, "locate_in_modes", stages, "locate in cluster modes (Alg. 5 step 11)")
    _wrap(pl, "fixed_image_points", stages, "hot-pixel filter")
    _wrap(pl, "build_subject_model", stages, "subject model (static trial)")
    _wrap(pl, "label_walk", stages, "labelling (Alg. 5)")
    _wrap(pl, "place_on_planes", stages, "plane check of labelled markers")
    _wrap(pl, "analyse_trajectories", stages, "gaps, resampling, events, kinematics, report")
    with open_recording(path) as rec, _clock(base, "analyse by stage"):
        pl.analyse(_Timed(rec, stages), scene)
    stages["other"] = [b - sum(v[i] for v in stages.values())
                       for i, b in enumerate(base["analyse by stage"])]  # fmt: skip
    print(json.dumps({
        "frames": n, "duration_s": n / 30.0, "peak_rss_mb": rss, "rss_before_mb": rss0,
        "rss_imports_mb": rss_imports,
        "base": base, "stages": stages, "status": report.status,
    }))  # fmt: skip


def speed(path: Path, scene) -> dict:
    scene_json = path.with_suffix(".scene.json")
    scene.save(scene_json)
    cmd = [sys.executable, __file__, "--speed-child", str(path), str(scene_json)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def fmt(x, n=1) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{n}f}"


def load_average() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def machine() -> str:
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next((ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "")
    return (
        f"`{' '.join(platform.uname())}`; CPU {model}; {os.cpu_count()} cores; "
        f"numpy {np.__version__}, cv2 {cv2.__version__}"
    )


def _events(rs: list[dict], key: str) -> tuple[float, float]:
    e = np.abs(np.concatenate([r[key] for r in rs])) if rs else np.array([])
    return (float(np.median(e)), 100.0 * float(np.mean(e <= 33.0))) if e.size else (np.nan, np.nan)


def position_table(every: list[dict]) -> list[str]:
    """The labelled markers' 3D error by marker and side, pooled over the walks."""
    pooled: dict[str, list[float]] = {}
    for r in every:
        for k, v in r["position_mm"].items():
            pooled.setdefault(k, []).extend(v)
    groups = {
        "all": [e for v in pooled.values() for e in v],
        "near side": [e for k, v in pooled.items() if k.startswith("near") for e in v],
        "far side": [e for k, v in pooled.items() if k.startswith("far") for e in v],
        **{k: pooled[k] for k in sorted(pooled, key=lambda k: (k.split()[1], k))},
    }
    lines = [
        "",
        "## 3D position of the labelled markers (issue #3's accuracy on the product path)",
        "",
        "The labelled trajectories (Alg. 5 with each marker's cluster mode, on its sagittal "
        "plane where the located depth is off it; before gap filling) against the true sphere "
        "centres, walking frames inside the truth passes; a wrong label counts with its wrong "
        "position. `bench_mocap.py` measures the motion-capture core alone (no labels).",
        "",
        "| markers | n | median mm | p95 mm | > 15 mm | > 50 mm |",
        "|---|---|---|---|---|---|",
    ]
    for k, v in groups.items():
        e = np.asarray(v)
        if not e.size:
            continue
        lines.append(
            f"| {k} | {e.size} | {np.median(e):.1f} | {np.percentile(e, 95):.1f} | "
            f"{100 * np.mean(e > 15):.1f} % | {100 * np.mean(e > 50):.1f} % |"
        )
    return lines


def report(walks, results, scene, cal_truth, spd, load_before, load_after, command) -> str:
    by_gait = {g: [r for w, r in zip(walks, results, strict=True) if w[0] == g]
               for g in ("normal", "hemiparetic")}  # fmt: skip
    every = [r for rs in by_gait.values() for r in rs]
    lines = [
        "# Gait analysis end to end on rendered sessions (bench/bench_gait.py, issue #4)",
        "",
        f"- Date: {datetime.datetime.now().isoformat(timespec='minutes')}",
        f"- Machine: {machine()}",
        f"- Command: `{command}`",
        f"- Load average (1, 5, 15 min) before: {load_before}; after: {load_after}",
        f"- {len(walks)} walks rendered as native recordings (default realism, interferer on the "
        "back wall; of the 16: normal and hemiparetic, 0.7-1.3 m/s, 1560-1850 mm, seeds 1-8, "
        "both first directions, 6-8 passes); scene from a rendered calibration recording "
        "through Alg. 4 "
        f"(depth bias {scene.depth_bias_mm:.1f} mm / scale {scene.depth_scale:.4f}; truth "
        f"{cal_truth.depth_bias_mm:.1f} / {cal_truth.depth_scale:.4f}); subject model from each "
        "session's static trial; `analyse_session(open_recording(path), scene)` = the product "
        "path of `analyse`.",
        "- Scoring: events = the report's per-side heel strikes / toe offs vs the true events "
        "inside the truth passes (nearest within 200 ms, else missed, by where: see the "
        "timing table); Table IV = accepted "
        "strides matched to the true stride starting within 100 ms; angles = hip / knee / ankle "
        "of the labelled trajectories (gap-filled, 100 Hz) inside the report's used passes vs "
        "the truth angles; labelling = walking frames inside the truth passes whose every "
        "visible detected marker carries its label and no label is wrong (detections matched "
        "to truth markers within 3 px, one to one).",
        "",
        "## Table IV: mean (SD) % error of the accepted strides",
        "",
        "| gait | step length | stride length | stance | swing | strides R / L (min per walk) |",
        "|---|---|---|---|---|---|",
        f"| paper | {PAPER['step']} | {PAPER['stride']} | {PAPER['stance']} | "
        f"{PAPER['swing']} | - |",
    ]
    for g, rs in by_gait.items():
        cells = []
        for k in PAPER:
            v = np.concatenate([r["pe"][k] for r in rs]) if rs else np.array([])
            sd = np.std(v, ddof=1) if v.size > 1 else np.nan
            cells.append(f"{fmt(np.mean(v) if v.size else np.nan, 2)} ({fmt(sd, 2)}) n={v.size}")
        nr = [r["n_acc"]["R"] for r in rs] or [0]
        nl = [r["n_acc"]["L"] for r in rs] or [0]
        lines.append(f"| {g} | " + " | ".join(cells) +
                     f" | {sum(nr)} / {sum(nl)} ({min(nr)} / {min(nl)}) |")  # fmt: skip
    lines += [
        "",
        "### Where the stance and swing errors come from: by foot and view",
        "",
        "Accepted strides by foot (hemiparetic walks: paretic / non-paretic) and by where the "
        "foot was in its pass (near or far side of the camera; the far foot is seen by its "
        "HEEL marker alone, so its toe off is inferred: docs/gait.md). Signed errors, mean "
        "(SD) ms; stance and swing mean % error.",
        "",
        "| foot | view | strides | heel strike | toe off | next heel strike | stance % | swing % |",
        "|---|---|---|---|---|---|---|---|",
    ]
    every_stride = [x for r in results for x in r["strides"]]
    for foot in ("normal", "paretic", "non-paretic"):
        for view in ("near", "far"):
            sel = [x for x in every_stride if x["foot"] == foot and x["view"] == view]
            if not sel:
                continue
            cells = [
                f"{fmt(np.mean([x[k] for x in sel]))} ({fmt(np.std([x[k] for x in sel]))})"
                for k in ("hs_ms", "to_ms", "next_hs_ms")
            ]
            pct = [fmt(np.mean([x[k] for x in sel]), 2) for k in ("stance", "swing")]
            lines.append(f"| {foot} | {view} | {len(sel)} | " + " | ".join(cells + pct) + " |")
    lines += [
        "",
        "## Heel-strike and toe-off timing (|error|, true events inside the passes)",
        "",
        "| gait | HS median ms | HS within 33 ms | TO median ms | TO within 33 ms | true HS / TO "
        "| missed HS / TO: " + " | ".join(MISSED) + " |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for g, rs in [*by_gait.items(), ("all", every)]:
        hs, to = _events(rs, "hs"), _events(rs, "to")
        n = {k: sum(r["n_true"][k] for r in rs) for k in ("hs", "to")}
        miss = [
            " / ".join(f"{100 * sum(r['missed'][c][k] for r in rs) / max(n[k], 1):.0f} %"
                       for k in ("hs", "to"))
            for c in MISSED
        ]  # fmt: skip
        cells = [f"{fmt(hs[0])}", f"{fmt(hs[1], 0)} %", f"{fmt(to[0])}", f"{fmt(to[1], 0)} %",
                 f"{n['hs']} / {n['to']}", *miss]  # fmt: skip
        lines.append(f"| {g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Timing is over the true events with a report event within 200 ms. Missed (no report "
        "event within 200 ms), in % of the true events inside the passes: *in a reported "
        "stride* are failures of the events; *steady part, no stride there* are strides the "
        "report does not have (a heel strike missed or refused); *pass end* are the gait "
        "initiation and termination steps of the truth (before its first or after its last "
        "steady heel strike of the pass), which the report leaves out by design: a stride "
        "needs both heel strikes inside the pass and a toe off between them.",
    ]
    lab_n = sum(r["labelling"]["frames"] for r in every)
    lab_ok = sum(r["labelling"]["correct"] for r in every)
    lab_m = sum(r["labelling"]["correct_but_merged"] for r in every)
    lines += [
        "",
        "## Per walk",
        "",
        "| walk | status | strides R / L (truth's steady) | HS / TO median ms | labelling: "
        "fully correct (merged blobs aside) | RMSE hip / knee / ankle deg |",
        "|---|---|---|---|---|---|",
    ]
    for w, r in zip(walks, results, strict=True):
        lab = r["labelling"]
        n = max(lab["frames"], 1)
        hs = np.median(np.abs(r["hs"])) if r["hs"] else np.nan
        to = np.median(np.abs(r["to"])) if r["to"] else np.nan
        rm = r["rmse"]
        lines.append(
            f"| {w[0]} s{w[1]} {w[2]} m/s {w[4]} mm {w[5]}p dir {w[6]:+d} | {r['status']} | "
            f"{r['n_acc']['R']} / {r['n_acc']['L']} ({r['n_steady']['R']} / "
            f"{r['n_steady']['L']}) | {fmt(hs)} / {fmt(to)} | "
            f"{100 * lab['correct'] / n:.1f} % ({100 * lab['correct_but_merged'] / n:.1f} %) | "
            f"{fmt(rm['hip'])} / {fmt(rm['knee'])} / {fmt(rm['ankle'])} |"
        )
    causes: dict = {}
    for r in every:
        for k, v in r["labelling"]["causes"].items():
            causes[k] = causes.get(k, 0) + v
    lines += [
        "",
        f"## Labelling: {100 * lab_ok / max(lab_n, 1):.1f} % of {lab_n} in-pass frames fully "
        f"correct; {100 * lab_m / max(lab_n, 1):.1f} % when a merged blob's label counts "
        "(goal 99.5 %)",
        "",
        "Label errors by marker (near / far side of the pass) and cause, in frames:",
        "",
        "| marker | cause | frames |",
        "|---|---|---|",
    ]
    for (marker, cause), v in sorted(causes.items(), key=lambda x: -x[1])[:15]:
        lines.append(f"| {marker} | {cause} | {v} |")
    lines += position_table(every)
    rmse = {j: np.array([r["rmse"][j] for r in every], float) for j in ("hip", "knee", "ankle")}
    # A walk without angles (no used pass) fails the goal: NaN is kept as the worst.
    worst = {j: float(np.max(v)) if v.size else np.nan for j, v in rmse.items()}
    hs_all, to_all = _events(every, "hs"), _events(every, "to")
    lines += [""]
    if spd is not None:
        wall, cpu = spd["base"]["analyse"]
        lines += [
            f"## Speed: {spd['duration_s']:.1f} s session ({spd['frames']} frames), one core",
            "",
            "A child process pinned to one core, one thread (OMP/OPENBLAS/MKL=1, "
            f"cv2.setNumThreads(1)): `analyse(open_recording(path), scene)` {SPEED_REPEATS} "
            "times, each after a baseline run decoding the recording alone, the fastest of "
            "each (CPU time) reported (the machine is shared: single runs of the same code "
            "varied 2.7-4.5 s on 2026-12-13), and the peak RSS (`VmHWM`); then once more "
            "with each stage timed (wall and CPU time; on a loaded machine the CPU time is "
            "the better estimate of a quiet core).",
            "",
            "| stage | wall s | CPU s |",
            "|---|---|---|",
            f"| **analyse, total** | **{wall:.2f}** | **{cpu:.2f}** |",
            f"| baseline: decode only | {spd['base']['decode only'][0]:.2f} | "
            f"{spd['base']['decode only'][1]:.2f} |",
        ]
        for k, (w_s, c_s) in spd["stages"].items():
            lines.append(f"| {k} | {w_s:.2f} | {c_s:.2f} |")
        lines += [
            f"| (sum of the staged run) | {spd['base']['analyse by stage'][0]:.2f} | "
            f"{spd['base']['analyse by stage'][1]:.2f} |",
            "",
            f"Peak RSS {spd['peak_rss_mb']:.0f} MB (after imports and the decode-only pass: "
            f"{spd['rss_before_mb']:.0f} MB; after imports alone {spd['rss_imports_mb']:.0f} "
            f"MB). Report status of this session: {spd['status']}.",
            "",
        ]
    pe = {k: np.concatenate([r["pe"][k] for r in every]) for k in PAPER}
    n_min = min(min(r["n_acc"].values()) for r in every)
    n_short = sum(min(r["n_steady"].values()) < 4 for r in every)
    goals = [
        ("Table IV means <= 1.0 %", ", ".join(f"{k} {fmt(np.mean(v) if v.size else np.nan, 2)}"
                                             for k, v in pe.items()),
         all(v.size and np.mean(v) <= 1.0 for v in pe.values())),
        ("HS and TO median <= 15 ms, >= 95 % within 33 ms",
         f"HS {fmt(hs_all[0])} ms / {fmt(hs_all[1], 0)} %, TO {fmt(to_all[0])} ms / "
         f"{fmt(to_all[1], 0)} %",
         hs_all[0] <= 15 and to_all[0] <= 15 and hs_all[1] >= 95 and to_all[1] >= 95),
        ("knee RMSE <= 3 deg every walk; hip, ankle <= 4", f"worst hip {fmt(worst['hip'])}, "
         f"knee {fmt(worst['knee'])}, ankle {fmt(worst['ankle'])}",
         worst["knee"] <= 3 and worst["hip"] <= 4 and worst["ankle"] <= 4),
        ("labelling >= 99.5 % of frames", f"{100 * lab_ok / max(lab_n, 1):.1f} %",
         lab_ok >= 0.995 * lab_n),
        (">= 4 accepted strides per side on every walk",
         f"min {n_min}; {n_short} of {len(every)} walks have fewer than 4 steady strides on a "
         "side in the truth", n_min >= 4),
    ]  # fmt: skip
    if spd is not None:
        goals.append(("30 s session <= 3 s on one core, peak memory <= 400 MB",
                      f"{spd['base']['analyse'][0]:.2f} s wall / {spd['base']['analyse'][1]:.2f}"
                      f" s CPU, {spd['peak_rss_mb']:.0f} MB",
                      spd["base"]["analyse"][1] <= 3.0 and spd["peak_rss_mb"] <= 400))  # fmt: skip
    lines += ["## Goals (issue #4)", "", "| goal | measured | met |", "|---|---|---|"]
    lines += [f"| {g} | {m} | {'yes' if ok else 'no'} |" for g, m, ok in goals]
    return "\n".join(lines) + "\n"


def main(args) -> None:
    load_before = load_average()
    walks = WALKS[::4] if args.quick else WALKS[: args.walks]  # quick: 2 normal, 2 hemiparetic
    cal_path = cached(CALIBRATION)
    scene = calibrate(cal_path)
    results = []
    for w in walks:
        t0 = time.perf_counter()
        config = session_config(*w)
        paretic = config.walking.paretic_side if config.gait == "hemiparetic" else None
        results.append(run_walk(cached(config), scene, paretic))
        print(f"{w}: {results[-1]['status']} in {time.perf_counter() - t0:.0f} s", flush=True)
    spd = None if args.no_speed else speed(cached(SPEED_SESSION), scene)
    text = report(walks, results, scene, load_truth(cal_path), spd, load_before, load_average(),
                  " ".join(["python bench/bench_gait.py", *sys.argv[1:]]))  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--walks", type=int, default=len(WALKS), help="walks to run (16)")
    ap.add_argument("--quick", action="store_true", help="4 walks (2 normal, 2 hemiparetic)")
    ap.add_argument("--no-speed", action="store_true", help="skip the 30 s speed session")
    ap.add_argument("--render-only", action="store_true", help="fill the cache and stop")
    ap.add_argument("--jobs", type=int, default=1, help="renderers with --render-only (1)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--speed-child", nargs=2, metavar=("RECORDING", "SCENE_JSON"),
                    help=argparse.SUPPRESS)  # fmt: skip
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    if args.speed_child:
        speed_child(*args.speed_child)
    elif args.render_only:
        render_all(args.walks, args.jobs)
    else:
        main(args)
