import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";
import { env } from "../../../env";

const ACTIVE = new Set(["queued", "running"]);

/** The patient's recordings; polled while a job is queued or running (live status). */
export const sessionsQuery = (id: string) =>
  queryOptions({
    queryKey: ["patients", id, "sessions"],
    queryFn: () => unwrap(api.GET("/api/v1/patients/{patient_id}/sessions",
                                  { params: { path: { patient_id: id }, query: { limit: 100 } } })),
    refetchInterval: (q) =>
      q.state.data?.items.some((s) => s.job && ACTIVE.has(s.job.state)) ? env.pollMs : env.pollMs * 5,
  });
export const useSessions = (id: string) => useQuery(sessionsQuery(id));
