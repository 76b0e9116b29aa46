import { keepPreviousData, queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

/** The whole caseload in one request: per patient the last session (also a failed one), the
 * walking-speed trend, adherence and the service's flags (GET /patients/summary). */
export const caseloadQuery = (q: string) =>
  queryOptions({
    queryKey: ["patients", "summary", q],
    queryFn: () => unwrap(api.GET("/api/v1/patients/summary", {
      params: { query: { q: q || undefined, limit: 500 } } })),
    placeholderData: keepPreviousData,
    staleTime: 60_000,
  });
export const useCaseload = (q: string) => useQuery(caseloadQuery(q));
