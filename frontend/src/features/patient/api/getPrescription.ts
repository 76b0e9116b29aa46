import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const prescriptionQuery = (id: string) =>
  queryOptions({ queryKey: ["patients", id, "prescription"], queryFn: () =>
    unwrap(api.GET("/api/v1/patients/{patient_id}/prescription", { params: { path: { patient_id: id } } })) });
export const usePrescription = (id: string) => useQuery(prescriptionQuery(id));
