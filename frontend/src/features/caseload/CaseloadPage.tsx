import { useDeferredValue, useMemo, useState } from "react";
import { Link } from "react-router-dom";
import { attentionScore, strokeClass } from "../../lib/clinical";
import { fmtDate, fmtNum } from "../../lib/format";
import { useCaseload } from "./api/getCaseload";

type SortKey = "attention" | "name" | "last" | "speed" | "trend";

export function CaseloadPage() {
  const [q, setQ] = useState("");
  const [sort, setSort] = useState<SortKey>("attention");
  const deferredQ = useDeferredValue(q);
  const patients = useCaseload(deferredQ.trim());

  const rows = useMemo(() => {
    const days = patients.data?.adherence_days ?? 28;
    const out = (patients.data?.items ?? []).map((p) => {
      const prescribed = Math.round((p.sessions_per_week * days) / 7);
      return { p, flags: p.flags, slope: p.walking_speed_slope_m_s_per_month,
               score: attentionScore(p.flags),
               adherence: { done: p.sessions_28d, prescribed, pct: p.adherence_pct },
               lastAny: p.last_recording_at ? new Date(p.last_recording_at).getTime() : 0 };
    });
    const by: Record<SortKey, (a: (typeof out)[0], b: (typeof out)[0]) => number> = {
      attention: (a, b) => b.score - a.score || a.p.display_name.localeCompare(b.p.display_name),
      name: (a, b) => a.p.display_name.localeCompare(b.p.display_name),
      last: (a, b) => a.lastAny - b.lastAny,
      speed: (a, b) => (a.p.last_walking_speed_m_s ?? 9) - (b.p.last_walking_speed_m_s ?? 9),
      trend: (a, b) => (a.slope ?? 0) - (b.slope ?? 0),
    };
    return out.sort(by[sort]);
  }, [patients.data, sort]);

  const counts = useMemo(() => {
    const c = { failed: 0, decline: 0, adherence: 0, improve: 0 };
    rows.forEach((r) => r.flags.forEach((f) => { if (f.kind in c) c[f.kind as keyof typeof c]++; }));
    return c;
  }, [rows]);

  return (
    <main id="main">
      <h1>Caseload</h1>
      <section aria-label="Summary" className="summary">
        <span className="pill bad">{counts.decline} declining</span>
        <span className="pill warn">{counts.adherence} not recording as prescribed</span>
        <span className="pill bad">{counts.failed} failed processing</span>
        <span className="pill good">{counts.improve} improving</span>
        <span className="muted" aria-live="polite">
          {patients.data ? `${patients.data.total} patients` : "Loading patients..."}
        </span>
      </section>
      <div className="toolbar">
        <label htmlFor="search">Search patients</label>
        <input id="search" type="search" placeholder="Name or reference" value={q}
               onChange={(e) => setQ(e.target.value)} />
        <label htmlFor="sort">Sort by</label>
        <select id="sort" value={sort} onChange={(e) => setSort(e.target.value as SortKey)}>
          <option value="attention">Needs attention</option>
          <option value="name">Name</option>
          <option value="last">Last session (oldest first)</option>
          <option value="speed">Walking speed (slowest first)</option>
          <option value="trend">Speed trend (worst first)</option>
        </select>
      </div>
      {patients.isError && <p role="alert" className="error">{String(patients.error)}</p>}
      <div className="table-wrap">
        <table className="caseload" aria-label="Patients, sorted by who needs attention">
          <thead>
            <tr>
              <th scope="col">Patient</th>
              <th scope="col">Last session</th>
              <th scope="col">Walking speed (m/s)</th>
              <th scope="col">Trend (m/s per month)</th>
              <th scope="col">Adherence ({patients.data?.adherence_days ?? 28} days)</th>
              <th scope="col">Flags</th>
            </tr>
          </thead>
          <tbody>
            {rows.map(({ p, flags, slope, adherence: a, lastAny }) => (
              <tr key={p.id} data-testid="patient-row">
                <td><Link to={`/patients/${p.id}`}>{p.display_name}</Link>
                  <div className="muted small">{p.ref}</div></td>
                <td>{lastAny ? fmtDate(new Date(lastAny).toISOString()) : "never"}</td>
                <td>{fmtNum(p.last_walking_speed_m_s, 2)}
                  <div className="muted small">{strokeClass(p.last_walking_speed_m_s) ?? ""}</div></td>
                <td>{slope == null ? "-" : (
                  <span className={slope < -0.02 ? "down" : slope > 0.02 ? "up" : ""}>
                    {slope > 0.02 ? "▲ " : slope < -0.02 ? "▼ " : "● "}{slope >= 0 ? "+" : ""}{slope.toFixed(3)}
                  </span>)}</td>
                <td>{`${a.done}/${a.prescribed} (${Math.round(a.pct)} %)`}</td>
                <td>
                  {flags.length === 0 && <span className="muted">none</span>}
                  <ul className="flags">
                    {flags.map((f) => (
                      <li key={f.kind} className={`flag flag-${f.kind}`}>{f.text}</li>))}
                  </ul>
                </td>
              </tr>
            ))}
          </tbody>
        </table>
      </div>
    </main>
  );
}
