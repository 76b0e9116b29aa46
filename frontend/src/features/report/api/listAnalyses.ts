import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const analysesQuery = (patientId: string) =>
  queryOptions({ queryKey: ["patients", patientId, "analyses"], staleTime: 60_000, queryFn: () =>
    unwrap(api.GET("/api/v1/patients/{patient_id}/analyses",
                   { params: { path: { patient_id: patientId }, query: { limit: 500 } } })) });
export const useAnalyses = (patientId: string | undefined) =>
  useQuery({ ...analysesQuery(patientId ?? ""), enabled: !!patientId });
