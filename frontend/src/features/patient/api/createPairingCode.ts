import { useMutation } from "@tanstack/react-query";
import { api, unwrap } from "../../../api/client";

export const useCreatePairingCode = (id: string) =>
  useMutation({ mutationFn: () => unwrap(api.POST("/api/v1/patients/{patient_id}/pairing-codes",
                                                  { params: { path: { patient_id: id } } })) });
