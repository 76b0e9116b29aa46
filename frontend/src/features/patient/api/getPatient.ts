import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const patientQuery = (id: string) =>
  queryOptions({ queryKey: ["patients", id], queryFn: () =>
    unwrap(api.GET("/api/v1/patients/{patient_id}", { params: { path: { patient_id: id } } })) });
export const usePatient = (id: string) => useQuery(patientQuery(id));
