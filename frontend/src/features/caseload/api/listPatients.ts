import { keepPreviousData, queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const patientsQuery = (q: string) =>
  queryOptions({
    queryKey: ["patients", "list", q],
    queryFn: () => unwrap(api.GET("/api/v1/patients", {
      params: { query: { q: q || undefined, limit: 500 } } })),
    placeholderData: keepPreviousData,
  });
export const usePatients = (q: string) => useQuery(patientsQuery(q));
