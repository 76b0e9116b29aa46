import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const analysisQuery = (id: string) =>
  queryOptions({ queryKey: ["analyses", id], staleTime: 60_000, queryFn: () =>
    unwrap(api.GET("/api/v1/analyses/{analysis_id}", { params: { path: { analysis_id: id } } })) });
export const useAnalysis = (id: string) => useQuery(analysisQuery(id));
