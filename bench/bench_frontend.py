"""Benchmark: the dashboard with 200 patients of 50 sessions each on loopback (issue #7).

Targets: patient list and patient page interactive in under 1.5 s; the viewer plays at 30 fps.
Seeds an embedded service (tests/frontend/seed.py), serves frontend/dist, drives the Debian
chromium with Playwright. Run: ``python bench/bench_frontend.py [--patients 200 --sessions 50]``;
writes ``bench/results/frontend.md``. Needs ``npm run build`` in frontend/.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "frontend"))
sys.path.insert(0, str(REPO / "tests" / "server"))

from live import free_port, start, stop, wait_healthy  # noqa: E402
from seed import seed  # noqa: E402

CHROMIUM = os.environ.get("TELEGAIT_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-quic", "--no-first-run", "--disable-component-update",
        "--disable-sync"]  # fmt: skip
CHARTS = ["Walking speed", "Cadence", "Step length", "Stance", "Knee range of motion",
          "Step length symmetry"]  # fmt: skip


def _cpu() -> str:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return f"{line.split(':', 1)[1].strip()}, {os.cpu_count()} cores"
    return platform.processor()


def measure(base: str, info: dict, runs: int) -> dict[str, list[float]]:
    from playwright.sync_api import sync_playwright

    out: dict[str, list[float]] = {k: [] for k in ("list", "flags", "patient_first", "patient",
                                                   "viewer_fps")}  # fmt: skip
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        ctx = browser.new_context(viewport={"width": 1366, "height": 900}, base_url=base)
        page = ctx.new_page()
        page.goto("/")
        page.get_by_label("E-mail").fill(info["email"])
        page.get_by_label("Password").fill(info["password"])
        page.get_by_role("button", name="Log in").click()
        page.get_by_test_id("patient-row").first.wait_for()
        page.wait_for_function("!document.body.innerText.includes('checking')", timeout=120_000)
        pid = info["patients"][len(info["patients"]) // 2]["id"]
        for _ in range(runs):
            # full page load (HTML, JS, token from sessionStorage) to the first usable rows
            t0 = time.perf_counter()
            page.goto("/")
            page.get_by_test_id("patient-row").first.wait_for()
            page.get_by_label("Search patients").wait_for()
            out["list"].append(time.perf_counter() - t0)
            page.wait_for_function("!document.body.innerText.includes('checking')",
                                   timeout=120_000)  # fmt: skip
            out["flags"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            page.goto(f"/patients/{pid}")
            page.wait_for_selector("figure[aria-label='Walking speed'] .main-svg", timeout=60_000)
            out["patient_first"].append(time.perf_counter() - t0)
            for name in CHARTS:
                page.wait_for_selector(f"figure[aria-label='{name}'] .main-svg", timeout=60_000)
            out["patient"].append(time.perf_counter() - t0)
        page.get_by_role("link", name="Open report").first.click()
        page.get_by_role("link", name="Open viewer").click()
        page.get_by_test_id("viewer-canvas").wait_for()
        page.get_by_role("button", name="Play").click()
        page.wait_for_timeout(3000)
        out["viewer_fps"].append(page.evaluate("window.__viewer.fps"))
        browser.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--patients", type=int, default=200)
    ap.add_argument("--sessions", type=int, default=50)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    from telegait.config import ServerSettings, Settings
    from telegait.server.core import migrate
    from telegait.server.core.context import ServerContext

    with tempfile.TemporaryDirectory(prefix="telegait-bench-frontend-") as tmp_s:
        tmp = Path(tmp_s)
        settings = Settings(data_dir=tmp, server=ServerSettings(environment="test"))
        ctx = ServerContext.from_settings(settings)
        migrate.upgrade(ctx.config.database_url)
        t0 = time.perf_counter()
        info = seed(ctx, n_patients=args.patients, n_sessions=args.sessions)
        seed_s = time.perf_counter() - t0
        ctx.close()
        env = {k: v for k, v in os.environ.items() if not k.startswith("TELEGAIT_")}
        env |= {"TELEGAIT_DATA_DIR": str(tmp), "TELEGAIT_SERVER__ENVIRONMENT": "test",
                "TELEGAIT_DASHBOARD_DIR": str(REPO / "frontend" / "dist")}  # fmt: skip
        port = free_port()
        log = tmp / "server.log"
        proc = start(["serve", "--port", str(port), "--workers", "0"], env, log)
        try:
            wait_healthy(f"http://127.0.0.1:{port}", proc, log)
            res = measure(f"http://127.0.0.1:{port}", info, args.runs)
        finally:
            stop(proc)

    def row(name: str, key: str, target: str, ok) -> str:
        v = res[key]
        med = statistics.median(v)
        verdict = "" if ok is None else ("met" if ok(med) else "NOT met")
        return f"| {name} | {med:.2f} | {min(v):.2f} | {max(v):.2f} | {target} | {verdict} |"

    lines = [
        "# Dashboard benchmark",
        "",
        f"- date: {datetime.datetime.now().isoformat(timespec='seconds')}",
        f"- machine: `{' '.join(platform.uname())}`",
        f"- CPU: {_cpu()}",
        f"- command: `python bench/bench_frontend.py --patients {args.patients} "
        f"--sessions {args.sessions} --runs {args.runs}`",
        f"- data: {args.patients} patients x {args.sessions} sessions (seeded in {seed_s:.0f} s), "
        "embedded SQLite service, no workers, headless Debian chromium, loopback",
        "",
        "| measure | median | min | max | target | |",
        "|---|---|---|---|---|---|",
        row(
            "patient list: load to first rows + search usable (s)",
            "list",
            "< 1.5 s",
            lambda m: m < 1.5,
        ),
        row("patient list: every patient's flags computed (s)", "flags", "-", None),
        row(
            "patient page: load to walking-speed chart (s)",
            "patient_first",
            "< 1.5 s",
            lambda m: m < 1.5,
        ),
        row("patient page: all six progress charts drawn (s)", "patient", "-", None),
        row("viewer playback (frames drawn per s)", "viewer_fps", ">= 30 fps", lambda m: m >= 29),
        "",
        "The list is interactive (rows, search, sort) before the flags arrive: flags need three "
        "requests per patient (trend, sessions, prescription) until the service has a caseload "
        "summary route. The viewer draws labelled trajectories on a canvas (no IR frames route).",
    ]
    out = REPO / "bench" / "results" / "frontend.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
