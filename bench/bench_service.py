"""Processing-service benchmark: ingest, dashboard reads, processing (loopback only).

    python bench/bench_service.py              # writes bench/results/service.md
    python bench/bench_service.py --reads-only # only the dashboard reads (rewrites that section)

1. Ingest: 20 simulated agents upload concurrently (one paired device each, 2 recordings of
   60 Kinect-sized frames); throughput (MB/s) and p95 latency of one part PUT.
2. Reads: 200 patients x 50 sessions seeded directly in PostgreSQL (analyses rows carrying a
   real GaitReport of the gait analysis), then VACUUM ANALYZE; the dashboard's main reads
   (patient list, a trend, a report, the caseload summary) by one reader alone and by 20
   concurrent readers, p50/p95 per read (goal p95 < 100 ms), and the CPU time per request of
   the API, PostgreSQL and the client; with 1 and with 2 API processes.
3. Processing: sessions per minute with 1 and with 2 worker processes (stub pipeline:
   tests/server/pipeline_stub.py, real trajectory analysis on a kinematic walker).

Needs PostgreSQL at 127.0.0.1:5432 (a fresh database is created and dropped) and Redis at
127.0.0.1:6379 (db 12). Every phase is bounded in count and time.
"""

from __future__ import annotations

import argparse
import datetime as dt
import http.client
import os
import platform
import re
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "server"))
sys.path.insert(0, str(REPO / "tests" / "gait"))

from conftest import create_pg_database, drop_pg_database  # noqa: E402
from live import bootstrap, free_port, server_env, start, stop, wait_healthy  # noqa: E402

from telegait.recording import RecordingHeader, RecordingWriter, iter_parts  # noqa: E402
from telegait.recording.header import CameraParams  # noqa: E402
from telegait.server.core import migrate  # noqa: E402

N_AGENTS, RECORDINGS_PER_AGENT, FRAMES = 20, 2, 60
N_PATIENTS, SESSIONS_PER_PATIENT = 200, 50
N_READERS, READS_PER_READER = 20, 60
PHASE_TIMEOUT_S = 300.0
REDIS_URL = "redis://127.0.0.1:6379/12"


def p(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def write_kinect_recording(path: Path, seed: int) -> Path:
    """60 frames of 512 x 424 IR and depth (noise, so the codec has real work)."""
    camera = CameraParams(width=512, height=424, fx=365.0, fy=365.0, cx=256.0, cy=212.0)
    rng = np.random.default_rng(seed)
    with RecordingWriter(path, RecordingHeader(kind="session", camera=camera), fsync=False,
                         frames_per_chunk=30) as w:  # fmt: skip
        for i in range(FRAMES):
            ir = rng.poisson(800, (424, 512)).astype(np.uint16)
            depth = (2500 + rng.normal(0, 3, (424, 512))).astype(np.uint16)
            w.write_frame(i * 33333, ir, depth)
    return path


def pair(client: httpx.Client, headers: dict, n: int) -> list[str]:
    tokens = []
    for i in range(n):
        r = client.post("/api/v1/patients", headers=headers,
                        json={"ref": f"agent-{i}", "display_name": f"Agent {i}"})  # fmt: skip
        pid = r.json()["id"]
        code = client.post(f"/api/v1/patients/{pid}/pairing-codes", headers=headers).json()["code"]
        tokens.append(
            client.post(
                "/api/v1/pairing/exchange", json={"code": code, "device_name": f"d{i}"}
            ).json()["token"]
        )
    return tokens


def agent_upload(base: str, token: str, paths: list[Path], latencies: list[float]) -> tuple:
    """One agent: every recording part by part, then finish; (bytes, job ids)."""
    auth = {"Authorization": f"Bearer {token}"}
    sent, jobs = 0, []
    with httpx.Client(base_url=base, timeout=60) as c:
        for path in paths:
            parts = list(iter_parts(path))
            c.post("/api/v1/ingest/recordings", headers=auth,
                   json={"recording_uid": parts[0].recording_id, "kind": "session"})  # fmt: skip
            for part in parts:
                t0 = time.perf_counter()
                r = c.put(f"/api/v1/ingest/recordings/{part.recording_id}/parts/{part.kind}/"
                          f"{part.index}", content=part.data,
                          headers={**auth, "X-Content-SHA256": part.sha256,
                                   "Content-Type": "application/octet-stream"})  # fmt: skip
                latencies.append(time.perf_counter() - t0)
                r.raise_for_status()
                sent += len(part.data)
            r = c.post(f"/api/v1/ingest/recordings/{parts[0].recording_id}/finish", headers=auth)
            r.raise_for_status()
            jobs.append(r.json()["job_id"])
    return sent, jobs


def bench_ingest(base: str, tokens: list[str], tmp: Path, batch: int) -> tuple[dict, list[str]]:
    paths = {
        i: [
            write_kinect_recording(tmp / f"a{i}-{batch}-{k}.tgr", seed=1000 * batch + 10 * i + k)
            for k in range(RECORDINGS_PER_AGENT)
        ]
        for i in range(len(tokens))
    }
    latencies: list[float] = []
    t0 = time.perf_counter()
    with ThreadPoolExecutor(len(tokens)) as pool:
        results = list(pool.map(lambda i: agent_upload(base, tokens[i], paths[i], latencies),
                                range(len(tokens))))  # fmt: skip
    wall = time.perf_counter() - t0
    total = sum(r[0] for r in results)
    return (
        {"agents": len(tokens), "recordings": sum(len(v) for v in paths.values()),
         "mb": total / 1e6, "wall_s": wall, "mb_s": total / 1e6 / wall,
         "parts": len(latencies), "p50_ms": 1000 * p(latencies, 50),
         "p95_ms": 1000 * p(latencies, 95)},
        [j for r in results for j in r[1]],
    )  # fmt: skip


def wait_jobs(db_url: str, job_ids: list[str], timeout_s: float) -> float:
    from sqlalchemy import create_engine, text

    engine = create_engine(db_url)
    ids = [uuid.UUID(j) for j in job_ids]
    t0 = time.perf_counter()
    try:
        while time.perf_counter() - t0 < timeout_s:
            with engine.connect() as c:
                done = c.execute(
                    text(
                        "SELECT count(*) FROM jobs WHERE id = ANY(:ids) AND state IN "
                        "('succeeded', 'failed')"
                    ),
                    {"ids": ids},
                ).scalar()
            if done == len(ids):
                return time.perf_counter() - t0
            time.sleep(0.2)
    finally:
        engine.dispose()
    raise TimeoutError(f"{len(job_ids)} jobs not done in {timeout_s} s")


def bench_processing(env: dict, db_url: str, job_ids: list[str], n_workers: int, log: Path) -> dict:
    procs = [start(["worker"], env, log) for _ in range(n_workers)]
    try:
        wall = wait_jobs(db_url, job_ids, PHASE_TIMEOUT_S)
    finally:
        for proc in procs:
            stop(proc)
    return {"workers": n_workers, "sessions": len(job_ids), "wall_s": wall,
            "per_min": 60 * len(job_ids) / wall}  # fmt: skip


def seed_reads(db_url: str, clinic_name: str) -> None:
    """200 patients x 50 analyses (real reports, varied numbers) straight into the database."""
    from pipeline_stub import analyse_recording  # noqa: F401  (walker on sys.path)
    from sqlalchemy import create_engine, insert, select
    from walker import synthetic_walk

    from telegait.gait.analyse import analyse_trajectories
    from telegait.server.accounts.models import Clinic
    from telegait.server.analyses.models import Analysis
    from telegait.server.analyses.service import key_numbers
    from telegait.server.devices.models import Device
    from telegait.server.patients.models import Patient
    from telegait.server.recordings.models import Recording

    reports = []
    for k in range(5):
        tr, _ = synthetic_walk(np.random.default_rng(k), duration_s=8.0, noise_mm=1.0,
                               stride_time_s=0.95 + 0.03 * k)  # fmt: skip
        reports.append(analyse_trajectories(tr, subject="bench").model_dump(mode="json"))
    engine = create_engine(db_url)
    now = dt.datetime.now(dt.UTC)
    with engine.begin() as c:
        clinic_id = c.execute(select(Clinic.id).where(Clinic.name == clinic_name)).scalar_one()
        for i in range(N_PATIENTS):
            pid = uuid.uuid4()
            c.execute(
                insert(Patient).values(
                    id=pid,
                    clinic_id=clinic_id,
                    ref=f"seed-{i:03d}",
                    display_name=f"Seeded {i:03d}",
                    created_at=now,
                )
            )
            device = uuid.uuid4()
            c.execute(insert(Device).values(id=device, patient_id=pid,
                                            name="seed", token_hash=uuid.uuid4().hex,
                                            created_at=now))  # fmt: skip
            recs, rows = [], []
            for j in range(SESSIONS_PER_PATIENT):
                rid, when = uuid.uuid4(), now - dt.timedelta(days=SESSIONS_PER_PATIENT - j)
                recs.append(dict(id=rid, patient_id=pid, device_id=device, uid=uuid.uuid4().hex,
                                 kind="session", state="complete", received_bytes=0,
                                 recorded_at=when, created_at=when))  # fmt: skip
                report = reports[(i + j) % len(reports)]
                rows.append(dict(id=uuid.uuid4(), recording_id=rid, patient_id=pid,
                                 pipeline_version="bench", recorded_at=when, status="ok",
                                 report=report, current=True, created_at=when, revision=0,
                                 **key_numbers(report)))  # fmt: skip
            c.execute(insert(Recording), recs)
            c.execute(insert(Analysis), rows)
    engine.dispose()


def read_targets(base: str, headers: dict) -> dict:
    """The seeded patients' ids and the first 20's analyses' ids (looked up before a measured
    run: these requests are not the reads measured)."""
    with httpx.Client(base_url=base, timeout=30) as c:
        patients = c.get("/api/v1/patients", headers=headers, params={"limit": 200}).json()
        seeded = [x["id"] for x in patients["items"] if x["ref"].startswith("seed-")]
        analyses = {
            pid: [a["id"] for a in c.get(f"/api/v1/patients/{pid}/analyses", headers=headers,
                                         params={"limit": 50}).json()]
            for pid in seeded[:20]
        }  # fmt: skip
    return {"seeded": seeded, "analyses": analyses}


def read_paths(targets: dict) -> dict:
    """The four dashboard reads: name -> k -> the k-th request's path and query."""
    seeded, analyses = targets["seeded"], targets["analyses"]
    page = "?limit=50&offset={}"
    return {
        "patient list (50)": lambda k: "/api/v1/patients" + page.format(50 * (k % 4)),
        "trend (50 points)": lambda k: (f"/api/v1/patients/{seeded[k % len(seeded)]}/trends"
                                        "?parameter=walking_speed_m_s"),
        "report (45 kB)": lambda k: f"/api/v1/analyses/{analyses[seeded[k % 20]][k % 50]}",
        "caseload summary (50)": lambda k: "/api/v1/patients/summary" + page.format(50 * (k % 4)),
    }  # fmt: skip


class Reader:
    """One dashboard reader: a kept-alive HTTP/1.1 connection of the standard library's
    http.client (a quarter of httpx's client CPU time per request, measured), sending what
    httpx sent (Accept, Accept-Encoding, Connection: keep-alive, User-Agent, Authorization)
    and checking the answer as ``raise_for_status`` did (2xx, body read to the end)."""

    def __init__(self, base: str, headers: dict) -> None:
        url = httpx.URL(base)
        self.conn = http.client.HTTPConnection(url.host, url.port, timeout=30)
        self.headers = {"Accept": "*/*", "Accept-Encoding": "gzip, deflate",
                        "Connection": "keep-alive", "User-Agent": "telegait-bench",
                        **headers}  # fmt: skip

    def get(self, path: str) -> bytes:
        self.conn.request("GET", path, headers=self.headers)
        response = self.conn.getresponse()
        body = response.read()
        if not 200 <= response.status < 300:
            raise RuntimeError(f"GET {path}: {response.status} {body[:200]!r}")
        return body

    def close(self) -> None:
        self.conn.close()


def bench_reads(base: str, headers: dict, n_readers: int, reads_per_reader: int,
                targets: dict) -> dict:  # fmt: skip
    reads = read_paths(targets)
    latencies: dict[str, list[float]] = {name: [] for name in reads}
    lock = threading.Lock()

    def reader(r: int) -> None:
        client = Reader(base, headers)
        try:
            for k in range(reads_per_reader):
                name = list(reads)[(r + k) % len(reads)]
                path = reads[name](r * reads_per_reader + k)
                t0 = time.perf_counter()
                client.get(path)
                dt_s = time.perf_counter() - t0
                with lock:
                    latencies[name].append(dt_s)
        finally:
            client.close()

    t0 = time.perf_counter()
    with ThreadPoolExecutor(n_readers) as pool:
        list(pool.map(reader, range(n_readers)))
    wall = time.perf_counter() - t0
    n = sum(len(v) for v in latencies.values())
    return {
        "wall_s": wall,
        "rps": n / wall,
        "n": n,
        "reads": {k: (len(v), 1000 * p(v, 50), 1000 * p(v, 95)) for k, v in latencies.items()},
    }


def machine() -> tuple[str, str]:
    uname = subprocess.run(["uname", "-a"], capture_output=True, text=True).stdout.strip()
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return uname, f"{cpu} ({os.cpu_count()} logical CPUs)"


# The A/B of the event loop and HTTP parser, measured in the same run: "uvloop" is the
# default (uvloop + httptools), "asyncio" the standard library's loop with h11 (pure Python).
SERVERS = {"uvloop": ["--loop", "uvloop", "--http", "httptools"],
           "asyncio": ["--loop", "asyncio", "--http", "h11"]}  # fmt: skip
READ_SETUPS = [(1, "uvloop"), (2, "asyncio"), (2, "uvloop")]


def api_args(port: int, processes: int, server: str = "uvloop") -> list[str]:
    return ["serve", "--port", str(port), "--workers", "0", "--no-migrate",
            "--api-processes", str(processes), *SERVERS[server]]  # fmt: skip


def vacuum_analyze(db_url: str) -> None:
    """What autovacuum does after a bulk load: statistics for the planner, the visibility map
    for index-only scans. Without it the fresh tables look empty to the planner."""
    import psycopg

    with psycopg.connect(db_url.replace("postgresql+psycopg", "postgresql"),
                         autocommit=True) as c:  # fmt: skip
        c.execute("VACUUM ANALYZE")


def cpu_ms(pids: list[int]) -> float:
    """User + system CPU time of these processes so far, ms (from /proc)."""
    ticks = 0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        ticks += int(fields[11]) + int(fields[12])
    return 1000 * ticks / os.sysconf("SC_CLK_TCK")


def pids_of(*args: str) -> list[int]:
    out = subprocess.run(["pgrep", *args], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def connections_by_process(port: int) -> list[int]:
    """How many established connections to ``port`` each server process holds (from ss),
    most first."""
    out = subprocess.run(["ss", "-tnpH", "state", "established", f"( sport = :{port} )"],
                         capture_output=True, text=True).stdout  # fmt: skip
    counts: dict[str, int] = {}
    for pid in re.findall(r"pid=(\d+)", out):
        counts[pid] = counts.get(pid, 0) + 1
    return sorted(counts.values(), reverse=True)


def wait_all_serving(base: str, processes: int, timeout_s: float = 60) -> None:
    """Until every one of the API's ``processes`` accepts connections: uvicorn's workers come
    up one after the other, and readers that connect before the last one is up all land on
    the others, for the whole run (their connections are kept alive)."""
    port = httpx.URL(base).port
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with ThreadPoolExecutor(4 * processes) as pool:
            readers = list(pool.map(lambda _: Reader(base, {}), range(4 * processes)))
            list(pool.map(lambda r: r.get("/healthz"), readers))
        serving = len(connections_by_process(port))
        for r in readers:
            r.close()
        if serving >= processes:
            return
        time.sleep(0.5)
    raise TimeoutError(f"not all {processes} API processes serve after {timeout_s} s")


def measured_reads(base: str, headers: dict, api: subprocess.Popen, n_readers: int,
                   reads_per_reader: int) -> dict:  # fmt: skip
    """bench_reads with the CPU time per request of the API processes, PostgreSQL's backends
    and this client process, the load average before and after, and how the readers'
    connections were spread over the API processes (sampled 1 s into the run)."""
    import resource

    def client_ms() -> float:
        r = resource.getrusage(resource.RUSAGE_SELF)
        return 1000 * (r.ru_utime + r.ru_stime)

    api_pids = [api.pid, *pids_of("-P", str(api.pid))]
    targets = read_targets(base, headers)
    spread: list[int] = []
    sampler = threading.Timer(1.0, lambda: spread.extend(connections_by_process(
        httpx.URL(base).port)))  # fmt: skip
    load_before = os.getloadavg()
    before = (cpu_ms(api_pids), cpu_ms(pids_of("-x", "postgres")), client_ms())
    sampler.start()
    result = bench_reads(base, headers, n_readers, reads_per_reader, targets)
    after = (cpu_ms(api_pids), cpu_ms(pids_of("-x", "postgres")), client_ms())
    sampler.cancel()
    result["cpu_ms"] = [(b - a) / result["n"] for a, b in zip(before, after, strict=True)]
    result["load"] = (load_before, os.getloadavg())
    result["connections"] = spread
    return result


def bench_read_setups(env: dict, headers: dict, log: Path) -> list[tuple[str, dict]]:
    """For each of READ_SETUPS (API processes, loop): one reader alone (service time), then
    N_READERS at once. A fresh port each time: the last server's may still be closing."""
    out = []
    for processes, server in READ_SETUPS:
        name = f"{processes}, {server}"
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        api = start(api_args(port, processes, server), env, log)
        try:
            wait_healthy(base, api, log)
            wait_all_serving(base, processes)
            # warm, as a server that has run a while: every process's pooled connections and
            # their prepared statements (psycopg prepares a statement at its 5th execution)
            bench_reads(base, headers, N_READERS, 20, read_targets(base, headers))
            alone = measured_reads(base, headers, api, 1, 80)
            print(f"{name}, 1 reader: {alone}", flush=True)
            loaded = measured_reads(base, headers, api, N_READERS, READS_PER_READER)
            print(f"{name}, {N_READERS} readers: {loaded}", flush=True)
        finally:
            stop(api)
        out.append((name, {"alone": alone, "loaded": loaded}))
    return out


def reads_section(
    seed_s: float, setups: list[tuple[str, dict]], full_run: bool = False
) -> list[str]:
    def load(r: dict) -> str:
        (a1, a5, a15), (b1, b5, b15) = r["load"]
        return f"{a1:.1f}/{a5:.1f}/{a15:.1f} -> {b1:.1f}/{b5:.1f}/{b15:.1f}"

    rows = []
    for processes, r in setups:
        for k, (n, p50, p95) in r["loaded"]["reads"].items():
            _, a50, a95 = r["alone"]["reads"][k]
            rows.append(f"| {k} | {processes} | {a50:.0f} / {a95:.0f} ms | {n} | {p50:.0f} ms "
                        f"| {p95:.0f} ms | {'yes' if p95 < 100 else 'no'} |")  # fmt: skip

    def spread(r: dict) -> str:
        return "/".join(str(n) for n in r.get("connections") or []) or "-"

    cpu = [f"| {processes} | {r[m]['rps']:.0f} | " + " | ".join(f"{x:.1f}" for x in r[m]["cpu_ms"])
           + f" | {spread(r[m])} | {load(r[m])} |"
           for processes, r in setups for m in ("alone", "loaded")]  # fmt: skip
    return [
        "## Dashboard reads",
        (
            "`python bench/bench_service.py`"
            if full_run
            else "`python bench/bench_service.py --reads-only` (this section only)"
        )
        + f", {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M UTC}, on {machine()[1]}",
        "",
        f"{N_PATIENTS} patients x {SESSIONS_PER_PATIENT} sessions seeded ({seed_s:.0f} s, then "
        "`VACUUM ANALYZE` as autovacuum would); the mix of four reads in turn, each also writing "
        f"its audit event. One reader alone ({4 * 20} requests: the service time), then "
        f"{N_READERS} concurrent readers ({N_READERS * READS_PER_READER} requests). "
        "Goal: p95 < 100 ms under the 20 readers. Loop: `uvloop` is the default (uvloop + "
        "httptools), `asyncio` the standard library's loop with h11 (`telegait serve --loop "
        "asyncio --http h11`), the A/B measured in the same run. Each server is first warmed "
        f"as one that has run a while ({N_READERS} readers x 20 requests: every process's pooled "
        "connections and their prepared statements) and waited for until all its API processes "
        "accept connections. Each reader is a thread with one kept-alive HTTP/1.1 connection of "
        "the standard library's `http.client` (a quarter of httpx's CPU per request, which "
        "shares these CPUs with the server), sending the headers httpx sent and checking each "
        "answer (2xx, body read); the client's CPU stays a column of its own below.",
        "",
        "| read | API processes, loop | alone p50 / p95 | n | p50 | p95 | goal met |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "CPU time per request (ms, all four reads averaged) of the API process(es), PostgreSQL's "
        "backends and the benchmark's client process, from /proc; the readers' connections per "
        "API process (sampled 1 s into the run); load average (1/5/15 min) before -> after:",
        "",
        "| API processes, loop | req/s | API | PostgreSQL | client | readers per process | load |",
        "|---|---|---|---|---|---|---|",
        *cpu,
        "",
        f"With {N_READERS} closed-loop readers, p95 < 100 ms needs a mean well under 100 ms, "
        f"i.e. well over {N_READERS} / 0.1 s = {N_READERS * 10} req/s. The CPU time per request "
        f"under load bounds what these {os.cpu_count()} CPUs could serve with nothing else "
        "running: "
        + ", ".join(
            f"{os.cpu_count() * 1000 / sum(r['loaded']['cpu_ms']):.0f} req/s with {processes}"
            for processes, r in setups
        )
        + ".",
    ]


def write_results(sections: dict[str, list[str]]) -> Path:
    """Write bench/results/service.md; sections not given keep the text of the last run."""
    out = REPO / "bench" / "results" / "service.md"
    old = out.read_text() if out.exists() else ""
    kept = {}
    for chunk in old.split("\n## ")[1:]:
        title = "## " + chunk.split("\n", 1)[0]
        kept[title.split(" (")[0]] = ("## " + chunk).rstrip("\n").split("\n")
    head = sections.pop("head", None) or old.split("\n## ")[0].rstrip("\n").split("\n")
    order = ["## Ingest", "## Dashboard reads", "## Processing"]
    body = []
    for name in order:
        lines = sections.get(name) or kept.get(name)
        if lines:
            body += ["", *lines]
    out.write_text("\n".join(head + body) + "\n")
    return out


def seed_for_reads(db_url: str) -> float:
    t0 = time.perf_counter()
    seed_reads(db_url, "E2E")
    vacuum_analyze(db_url)
    return time.perf_counter() - t0


def reads_only() -> int:
    """Only the dashboard reads (``--reads-only``): rewrites that section of the results."""
    db_url = create_pg_database()
    tmp = Path(tempfile.mkdtemp(prefix="telegait-bench-"))
    try:
        migrate.upgrade(db_url)
        env = server_env(tmp, database_url=db_url, queue_url=REDIS_URL)
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        api = start(api_args(port, 1), env, tmp / "api.log")
        try:
            wait_healthy(base, api, tmp / "api.log")
            with httpx.Client(base_url=base, timeout=30) as client:
                headers, _, _ = bootstrap(client, db_url)
        finally:
            stop(api)
        print("seeding 200 x 50 ...", flush=True)
        seed_s = seed_for_reads(db_url)
        setups = bench_read_setups(env, headers, tmp / "api.log")
    finally:
        drop_pg_database(db_url)
    print(f"wrote {write_results({'## Dashboard reads': reads_section(seed_s, setups)})}")
    return 0


def main() -> int:
    import redis

    redis.Redis.from_url(REDIS_URL).flushdb()
    db_url = create_pg_database()
    tmp = Path(tempfile.mkdtemp(prefix="telegait-bench-"))
    try:
        migrate.upgrade(db_url)
        env = server_env(tmp, database_url=db_url, queue_url=REDIS_URL,
                         device_rate_per_s="10000", device_burst="10000")  # fmt: skip
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        api = start(api_args(port, 1), env, tmp / "api.log")
        try:
            wait_healthy(base, api, tmp / "api.log")
            with httpx.Client(base_url=base, timeout=30) as client:
                headers, _, _ = bootstrap(client, db_url)
                tokens = pair(client, headers, N_AGENTS)
            print("ingest ...", flush=True)
            ingest, jobs_1 = bench_ingest(base, tokens, tmp, 0)
            print(ingest, flush=True)
            print("processing, 1 worker ...", flush=True)
            proc_1 = bench_processing(env, db_url, jobs_1, 1, tmp / "worker.log")
            print(proc_1, flush=True)
            _, jobs_2 = bench_ingest(base, tokens, tmp, 1)
            print("processing, 2 workers ...", flush=True)
            proc_2 = bench_processing(env, db_url, jobs_2, 2, tmp / "worker.log")
            print(proc_2, flush=True)
        finally:
            stop(api)
        print("seeding 200 x 50 ...", flush=True)
        seed_s = seed_for_reads(db_url)
        setups = bench_read_setups(env, headers, tmp / "api.log")
    finally:
        drop_pg_database(db_url)
    uname, cpu = machine()
    head = [
        "# Processing-service benchmark",
        "",
        f"`python bench/bench_service.py`, {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M UTC}",
        "",
        f"- Machine: `{uname}`",
        f"- CPU: {cpu}",
        "- API: `telegait serve --workers 0` (one uvicorn process; the reads also with "
        "`--api-processes 2`), PostgreSQL 127.0.0.1, Redis queue, local blob folder; clients on "
        "loopback, on the same CPUs. Other work may share the machine (see the load average).",
    ]
    ingest_lines = [
        "## Ingest",
        f"{ingest['agents']} agents at once, {ingest['recordings']} recordings of {FRAMES} frames "
        f"512 x 424 (IR + depth), {ingest['parts']} parts, {ingest['mb']:.0f} MB.",
        "",
        "| throughput | wall | part PUT p50 | part PUT p95 |",
        "|---|---|---|---|",
        f"| {ingest['mb_s']:.1f} MB/s | {ingest['wall_s']:.1f} s | {ingest['p50_ms']:.0f} ms "
        f"| {ingest['p95_ms']:.0f} ms |",
    ]
    processing_lines = [
        "## Processing (stub pipeline: real trajectory analysis of a kinematic walker)",
        "",
        "| workers | sessions | wall | sessions/min |",
        "|---|---|---|---|",
        *[f"| {r['workers']} | {r['sessions']} | {r['wall_s']:.1f} s | {r['per_min']:.0f} |"
          for r in (proc_1, proc_2)],
        "",
        f"Speed-up of 2 workers over 1: {proc_2['per_min'] / proc_1['per_min']:.2f}x. The real "
        "pipeline (motion capture of every frame) was not measured here.",
    ]  # fmt: skip
    out = write_results({"head": head, "## Ingest": ingest_lines,
                         "## Dashboard reads": reads_section(seed_s, setups, full_run=True),
                         "## Processing": processing_lines})  # fmt: skip
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reads-only", action="store_true",
                        help="only the dashboard reads (rewrites that section)")  # fmt: skip
    sys.exit(reads_only() if parser.parse_args().reads_only else main())
