import { queryOptions, useQuery } from "@tanstack/react-query";
import { api, ApiError, unwrap } from "../../../api/client";

/** The latest subject model, or null when the patient has none yet (404). */
export const modelQuery = (id: string) =>
  queryOptions({ queryKey: ["patients", id, "model"], queryFn: async () => {
    try {
      return await unwrap(api.GET("/api/v1/patients/{patient_id}/model",
                                  { params: { path: { patient_id: id } } }));
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) return null;
      throw e;
    }
  } });
export const useModel = (id: string) => useQuery(modelQuery(id));
