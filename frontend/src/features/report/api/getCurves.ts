import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const curvesQuery = (id: string) =>
  queryOptions({ queryKey: ["analyses", id, "curves"], staleTime: 60_000, queryFn: () =>
    unwrap(api.GET("/api/v1/analyses/{analysis_id}/curves", { params: { path: { analysis_id: id } } })) });
export const useCurves = (id: string) => useQuery(curvesQuery(id));
