import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, ApiError, unwrap } from "../../../api/client";

/** The latest calibration (scene), or null when the patient has not calibrated (404). */
export const sceneQuery = (id: string) =>
  queryOptions({ queryKey: ["patients", id, "scene"], queryFn: async () => {
    try {
      return await unwrap(api.GET("/api/v1/patients/{patient_id}/scene",
                                  { params: { path: { patient_id: id } } }));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) return null;
      throw e;
    }
  } });
export const useScene = (id: string) => useQuery(sceneQuery(id));
