"""Benchmark: render a ~20 s default session (target: under 60 s on this machine).

Run: ``python bench/bench_simulate.py``; writes ``bench/results/simulate.md``.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import time
from pathlib import Path

from telegait.simulate import RealismConfig, SessionConfig, simulate_session


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    cfg = SessionConfig(seed=1, n_passes=4, turn_s=1.2, static_s=3.0)
    t0 = time.perf_counter()
    sim = simulate_session(cfg)
    truth = sim.truth
    t_truth = time.perf_counter() - t0
    t1, c1 = time.perf_counter(), time.process_time()
    n = sum(1 for _ in sim.frames())
    t_render, c_render = time.perf_counter() - t1, time.process_time() - c1
    ideal = simulate_session(cfg.model_copy(update={"realism": RealismConfig.ideal()}))
    t2 = time.perf_counter()
    for _ in ideal.frames():
        pass
    t_ideal = time.perf_counter() - t2
    duration = n / cfg.fps
    total = t_truth + t_render
    uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# Simulator benchmark",
        "",
        f"- date: {datetime.datetime.now().isoformat(timespec='seconds')}",
        f"- machine: `{uname}`",
        f"- CPU: {_cpu_model()}, {os.cpu_count()} cores",
        "- command: `python bench/bench_simulate.py`",
        f"- session: default realism, {cfg.n_passes} passes, {n} frames = {duration:.1f} s,"
        f" {len(truth.steps)} heel strikes",
        "",
        "| stage | time (s) | per frame (ms) |",
        "|---|---|---|",
        f"| plan + truth | {t_truth:.1f} | {1000 * t_truth / n:.1f} |",
        f"| render all frames | {t_render:.1f} | {1000 * t_render / n:.1f} |",
        f"| (render CPU time) | {c_render:.1f} | {1000 * c_render / n:.1f} |",
        f"| baseline, same run: ideal render | {t_ideal:.1f} | {1000 * t_ideal / n:.1f} |",
        f"| total | {total:.1f} | {1000 * total / n:.1f} |",
        "",
        f"Target: a 20 s session in under 60 s -> scaled to 20 s: {total * 20 / duration:.1f} s"
        f" ({'met' if total * 20 / duration < 60 else 'NOT met'}).",
    ]
    out = Path(__file__).parent / "results" / "simulate.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
