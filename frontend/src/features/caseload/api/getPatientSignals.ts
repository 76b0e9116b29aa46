import { queryOptions, useQueries } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";
import { ADHERENCE_DAYS, type Signals } from "../../../lib/clinical";

/** What the caseload needs per patient: walking-speed trend, recent sessions (also failed
 * ones) and the prescription. Three calls per patient until the service has a caseload
 * summary route (docs/frontend.md, "Missing"). */
async function fetchSignals(patientId: string): Promise<Signals> {
  const path = { patient_id: patientId };
  const since = new Date(Date.now() - ADHERENCE_DAYS * 86_400_000).toISOString();
  const [trend, sessions, rx] = await Promise.all([
    unwrap(api.GET("/api/v1/patients/{patient_id}/trends",
                   { params: { path, query: { parameter: "walking_speed_m_s" } } })),
    unwrap(api.GET("/api/v1/patients/{patient_id}/sessions",
                   { params: { path, query: { kind: "session", limit: 100, since } } })),
    unwrap(api.GET("/api/v1/patients/{patient_id}/prescription", { params: { path } })),
  ]);
  const latest = sessions.items[0];
  return {
    speeds: trend.points.filter((p) => p.value != null)
      .map((p) => ({ t: new Date(p.recorded_at).getTime(), value: p.value as number })),
    sessionTimes: sessions.items.map((s) => new Date(s.recorded_at ?? s.completed_at ?? 0).getTime()),
    lastFailedReason: latest?.job?.state === "failed" ? latest.job.last_error ?? "unknown reason" : null,
    prescribedPerWeek: rx.sessions_per_week,
  };
}

export const signalsQuery = (patientId: string) =>
  queryOptions({ queryKey: ["patients", patientId, "signals"], queryFn: () => fetchSignals(patientId),
                 staleTime: 60_000 });
export const usePatientSignals = (ids: string[]) =>
  useQueries({ queries: ids.map((id) => signalsQuery(id)) });
