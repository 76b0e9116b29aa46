import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const devicesQuery = (id: string) =>
  queryOptions({ queryKey: ["patients", id, "devices"], queryFn: () =>
    unwrap(api.GET("/api/v1/patients/{patient_id}/devices", { params: { path: { patient_id: id } } })) });
export const useDevices = (id: string) => useQuery(devicesQuery(id));
