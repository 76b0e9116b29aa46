import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const trendQuery = (id: string, parameter: string) =>
  queryOptions({ queryKey: ["patients", id, "trends", parameter], staleTime: 30_000, queryFn: () =>
    unwrap(api.GET("/api/v1/patients/{patient_id}/trends",
                   { params: { path: { patient_id: id }, query: { parameter } } })) });
export const useTrend = (id: string, parameter: string) => useQuery(trendQuery(id, parameter));
