import { useMutation, useQueryClient } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const useRevokeDevice = (patientId: string) => {
  const qc = useQueryClient();
  return useMutation({
    mutationFn: (deviceId: string) => unwrap(api.POST("/api/v1/devices/{device_id}/revoke",
                                                      { params: { path: { device_id: deviceId } } })),
    onSuccess: () => qc.invalidateQueries({ queryKey: ["patients", patientId, "devices"] }),
  });
};
