import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { Link, useParams } from "react-router-dom";
import { Chart } from "../../components/Chart";
import { useAnalysis } from "./api/getAnalysis";
import { useFrame } from "./api/getFrame";
import { useTrajectories } from "./api/getTrajectories";
import { buildScene, frameAt, SEGMENTS, type Scene, type Vec } from "./scene";

type Ev = { side: string; kind: "heel strike" | "toe off"; t: number };
const RGB: Record<string, string> = { L: "31,119,180", R: "214,39,40" };
declare global { interface Window { __viewer?: { frames: number; startedAt: number; fps: number } } }

function draw(ctx: CanvasRenderingContext2D, scene: Scene, f: number, view: "side" | "3d", yaw: number, pitch: number) {
  const { width: w, height: h } = ctx.canvas;
  ctx.fillStyle = "#10151c";
  ctx.fillRect(0, 0, w, h);
  const frame = scene.pts[f];
  const hipIdx = scene.names.findIndex((n) => n.includes("HIP"));
  const cx = frame[hipIdx]?.[0] ?? (scene.fwdRange[0] + scene.fwdRange[1]) / 2;
  const s = h / 2000; // px per mm
  const proj = (p: Vec): [number, number] => {
    if (view === "side") return [w / 2 + (p[0] - cx) * s, h - 20 - p[2] * s];
    const x = p[0] - cx; const y = p[1]; const z = p[2] - 900;
    const cy = Math.cos(yaw); const sy = Math.sin(yaw);
    const x1 = x * cy - y * sy; const y1 = x * sy + y * cy;
    const cp = Math.cos(pitch); const sp = Math.sin(pitch);
    const z1 = z * cp - y1 * sp;
    return [w / 2 + x1 * s, h / 2 - z1 * s];
  };
  // floor line / grid
  ctx.strokeStyle = "#4a5561";
  ctx.lineWidth = 1;
  ctx.beginPath();
  for (let g = -3000; g <= 3000; g += 500) {
    const a = proj([cx + g, -600, 0]); const b = proj([cx + g, 600, 0]);
    ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
  }
  const a = proj([cx - 3000, 0, 0]); const b = proj([cx + 3000, 0, 0]);
  ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
  ctx.stroke();
  for (const side of ["L", "R"]) {
    const idx = (m: string) => scene.names.indexOf(`${side}_${m}`);
    ctx.strokeStyle = `rgb(${RGB[side]})`;
    ctx.lineWidth = 3;
    ctx.beginPath();
    for (const [m0, m1] of SEGMENTS) {
      const p0 = frame[idx(m0)]; const p1 = frame[idx(m1)];
      if (!p0 || !p1) continue;
      const q0 = proj(p0); const q1 = proj(p1);
      ctx.moveTo(q0[0], q0[1]); ctx.lineTo(q1[0], q1[1]);
    }
    ctx.stroke();
  }
  frame.forEach((p, i) => {
    if (!p) return;
    const [x, y] = proj(p);
    ctx.fillStyle = scene.names[i].startsWith("L") ? "#9fd0ff" : "#ffb3b3";
    ctx.beginPath(); ctx.arc(x, y, 4, 0, Math.PI * 2); ctx.fill();
  });
  ctx.fillStyle = "#fff";
  ctx.font = "13px system-ui";
  ctx.fillText(`t = ${scene.t[f].toFixed(2)} s   frame ${f + 1}/${scene.t.length}`, 10, 18);
}

type CameraFrame = NonNullable<ReturnType<typeof useFrame>["data"]>;

/** The IR frame scaled into the canvas with the labelled markers on top (image pixels). */
function drawCamera(ctx: CanvasRenderingContext2D, cam: CameraFrame, t: number, label: string) {
  const { width: w, height: h } = ctx.canvas;
  const { width: iw, height: ih } = cam.markers;
  const s = Math.min(w / iw, h / ih);
  const ox = (w - iw * s) / 2; const oy = (h - ih * s) / 2;
  ctx.fillStyle = "#10151c";
  ctx.fillRect(0, 0, w, h);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(cam.image, ox, oy, iw * s, ih * s);
  for (const m of cam.markers.markers) {
    if (!m.uv_px) continue;
    ctx.fillStyle = m.name.startsWith("L") ? "#9fd0ff" : "#ffb3b3";
    ctx.beginPath(); ctx.arc(ox + (m.uv_px[0] + 0.5) * s, oy + (m.uv_px[1] + 0.5) * s, 4, 0, Math.PI * 2); ctx.fill();
  }
  ctx.fillStyle = "#fff";
  ctx.font = "13px system-ui";
  ctx.fillText(`t = ${t.toFixed(2)} s   ${label}`, 10, 18);
}

export function ViewerPage() {
  const { analysisId = "" } = useParams();
  const a = useAnalysis(analysisId);
  const tr = useTrajectories(analysisId);
  const scene = useMemo(() => (tr.data ? buildScene(tr.data) : null), [tr.data]);
  const [frame, setFrame] = useState(0);
  const [playing, setPlaying] = useState(false);
  const [view, setView] = useState<"side" | "3d" | "camera">("side");
  const [yaw, setYaw] = useState(-0.6);
  const canvas = useRef<HTMLCanvasElement>(null);
  const frameRef = useRef(0);
  const viewRef = useRef(view);
  viewRef.current = view;
  const yawRef = useRef(yaw);
  yawRef.current = yaw;
  const n = scene?.t.length ?? 0;
  // Camera view: trajectory sample k is recording frame first_trajectory_frame + k (asked
  // once with frame 0); frames are fetched while paused, playback draws the trajectories.
  const first = useFrame(analysisId, view === "camera" ? 0 : null);
  const offset = first.data?.markers.first_trajectory_frame;
  const cam = useFrame(analysisId, view === "camera" && !playing && offset != null ? offset + frame : null);

  const events = useMemo<Ev[]>(() => {
    const r = a.data?.report as { sides?: Record<string, { heel_strike_s: number[]; toe_off_s: number[] }> } | undefined;
    const out: Ev[] = [];
    for (const [side, s] of Object.entries(r?.sides ?? {})) {
      s.heel_strike_s.forEach((t) => out.push({ side, kind: "heel strike", t }));
      s.toe_off_s.forEach((t) => out.push({ side, kind: "toe off", t }));
    }
    return out.sort((x, y) => x.t - y.t);
  }, [a.data]);

  useEffect(() => {
    frameRef.current = frame;
    const ctx = canvas.current?.getContext("2d");
    if (!ctx || !scene) return;
    const f = Math.min(frame, n - 1);
    if (view === "camera" && cam.data) drawCamera(ctx, cam.data, scene.t[f], `frame ${f + 1}/${n} (IR)`);
    else draw(ctx, scene, f, view === "3d" ? "3d" : "side", yaw, 0.35);
  }, [scene, frame, view, yaw, n, cam.data]);

  // Playback at the recording's rate (t_s), one canvas draw per animation frame.
  useEffect(() => {
    if (!playing || !scene) return;
    let raf = 0;
    const t0 = performance.now();
    const start = scene.t[frameRef.current] - scene.t[0];
    const stats = { frames: 0, startedAt: t0, fps: 0 };
    window.__viewer = stats;
    const tick = (now: number) => {
      const t = scene.t[0] + ((start + (now - t0) / 1000) % (scene.t[n - 1] - scene.t[0]));
      const f = frameAt(scene.t, t);
      const ctx = canvas.current?.getContext("2d");
      if (ctx) draw(ctx, scene, f, viewRef.current === "3d" ? "3d" : "side", yawRef.current, 0.35); // no React render per frame
      frameRef.current = f;
      if (stats.frames % 10 === 0) setFrame(f); // slider and label at ~6 Hz
      stats.frames++;
      stats.fps = (stats.frames * 1000) / Math.max(1, now - t0);
      raf = requestAnimationFrame(tick);
    };
    raf = requestAnimationFrame(tick);
    return () => cancelAnimationFrame(raf);
  }, [playing, scene, n]);

  const step = useCallback((d: number) => {
    setPlaying(false);
    setFrame(Math.max(0, Math.min(n - 1, frameRef.current + d)));
  }, [n]);
  const onKey = (e: React.KeyboardEvent) => {
    if (e.key === " ") { e.preventDefault(); setPlaying((p) => !p); }
    else if (e.key === "ArrowRight") { e.preventDefault(); step(1); }
    else if (e.key === "ArrowLeft") { e.preventDefault(); step(-1); }
  };

  const heel = useMemo(() => {
    if (!scene) return [];
    const traces: unknown[] = [];
    for (const side of ["L", "R"]) {
      const i = scene.names.indexOf(`${side}_HEEL`);
      if (i < 0) continue;
      traces.push({ x: scene.t, y: scene.pts.map((f) => f[i]?.[2] ?? null), type: "scatter", mode: "lines",
                    name: `${side === "L" ? "Left" : "Right"} heel height`, line: { color: `rgb(${RGB[side]})` } });
      for (const kind of ["heel strike", "toe off"] as const) {
        const ev = events.filter((e) => e.side === side && e.kind === kind);
        traces.push({ x: ev.map((e) => e.t), y: ev.map((e) => scene.pts[frameAt(scene.t, e.t)][i]?.[2] ?? null),
                      customdata: ev.map((e) => e.t), type: "scatter", mode: "markers", name: `${side} ${kind}`,
                      marker: { size: 10, color: `rgb(${RGB[side]})`, symbol: kind === "heel strike" ? "triangle-down" : "triangle-up-open" } });
      }
    }
    return traces;
  }, [scene, events]);
  const cursor = playing ? -1 : frame;
  const heelLayout = useMemo(() => ({ xaxis: { title: { text: "Time (s)" } }, yaxis: { title: { text: "Heel height above floor (mm)" } },
    shapes: scene && cursor >= 0 ? [{ type: "line", x0: scene.t[cursor], x1: scene.t[cursor], yref: "paper", y0: 0, y1: 1, line: { color: "#333", dash: "dot" } }] : [] }),
  [scene, cursor]);
  const jump = useCallback((p: { x: unknown }) => { if (scene && typeof p.x === "number") { setPlaying(false); setFrame(frameAt(scene.t, p.x)); } }, [scene]);

  return (
    <main id="main">
      <nav aria-label="Breadcrumb" className="crumbs"><Link to="/">Caseload</Link> /{" "}
        {a.data && <Link to={`/patients/${a.data.patient_id}`}>Patient</Link>} / <Link to={`/analyses/${analysisId}`}>Report</Link> / Viewer</nav>
      <h1>Session viewer</h1>
      <p className="notice small">
        {view !== "camera" ? "Showing the labelled 3D marker trajectories; the camera view shows the IR frames under the markers."
          : first.isError || (first.data && offset == null) ? "No IR frames for this session: showing the trajectories."
          : playing ? "IR frames are shown while paused; playback draws the trajectories."
          : "IR frame (log scale) with the labelled markers."}</p>
      {tr.isError && <p role="alert" className="error">No trajectories: {String(tr.error)}</p>}
      {!scene ? <p className="muted">Loading trajectories...</p> : (
        <div className="viewer">
          <div>
            <canvas ref={canvas} width={720} height={420} tabIndex={0} onKeyDown={onKey} data-testid="viewer-canvas"
                    aria-label={`Marker view, ${view === "side" ? "side" : view === "3d" ? "3D" : "camera"}; space plays, arrow keys step`}
                    role="img"
                    onPointerMove={(e) => { if (view === "3d" && e.buttons) setYaw((y) => y + e.movementX * 0.01); }} />
            <div className="toolbar" role="group" aria-label="Playback">
              <button onClick={() => setPlaying((p) => !p)} aria-pressed={playing}>{playing ? "Pause" : "Play"}</button>
              <button onClick={() => step(-1)} aria-label="Previous frame">◀ Frame</button>
              <button onClick={() => step(1)} aria-label="Next frame">Frame ▶</button>
              <label htmlFor="scrub">Frame</label>
              <input id="scrub" type="range" min={0} max={n - 1} value={frame}
                     onChange={(e) => { setPlaying(false); setFrame(Number(e.target.value)); }} />
              <span data-testid="frame-label">{frame + 1} / {n}</span>
              <label htmlFor="view">View</label>
              <select id="view" value={view} onChange={(e) => setView(e.target.value as "side" | "3d" | "camera")}>
                <option value="side">Side (sagittal)</option><option value="3d">3D (drag to rotate)</option>
                <option value="camera">Camera (IR frame)</option>
              </select>
            </div>
          </div>
          <section aria-label="Gait events" className="events">
            <h2>Gait events</h2>
            <p className="small muted">Select an event to jump to its frame. Moving or deleting events and rejecting
              strides needs the service's corrections route (not available yet).</p>
            <ol className="plain event-list">
              {events.map((e, i) => (
                <li key={i}><button className="link" onClick={() => { setPlaying(false); setFrame(frameAt(scene.t, e.t)); }}>
                  {e.side === "L" ? "Left" : "Right"} {e.kind} at {e.t.toFixed(2)} s</button></li>))}
            </ol>
          </section>
        </div>
      )}
      {scene && <Chart title="Heel trajectory with detected events" data={heel} layout={heelLayout} onPointClick={jump} />}
    </main>
  );
}
