import { useState } from "react";
import { fmtDateTime } from "../../lib/format";
import { useCreatePairingCode } from "./api/createPairingCode";
import { useDevices } from "./api/listDevices";
import { useRevokeDevice } from "./api/revokeDevice";

export function Devices({ patientId }: { patientId: string }) {
  const devices = useDevices(patientId);
  const create = useCreatePairingCode(patientId);
  const revoke = useRevokeDevice(patientId);
  const [confirm, setConfirm] = useState<string | null>(null);
  return (
    <section className="card" aria-label="Paired devices">
      <h2>Paired devices</h2>
      <ul className="plain">
        {(devices.data ?? []).map((d) => (
          <li key={d.id} data-testid="device">
            <strong>{d.name}</strong>{" "}
            {d.revoked_at ? <span className="muted">revoked {fmtDateTime(d.revoked_at)}</span> : (
              <>
                <span className="muted small">last seen {fmtDateTime(d.last_seen_at)}</span>{" "}
                {confirm === d.id ? (
                  <>
                    <button className="danger" onClick={() => { revoke.mutate(d.id); setConfirm(null); }}>
                      Confirm revoke</button>{" "}
                    <button onClick={() => setConfirm(null)}>Cancel</button>
                  </>
                ) : <button onClick={() => setConfirm(d.id)}>Revoke {d.name}</button>}
              </>
            )}
          </li>
        ))}
        {devices.data?.length === 0 && <li className="muted">No device paired.</li>}
      </ul>
      <button onClick={() => create.mutate()} disabled={create.isPending}>Create pairing code</button>
      {create.data && (
        <p role="status" className="code-box">Pairing code: <strong data-testid="pairing-code">{create.data.code}</strong>
          <span className="muted small"> (valid until {fmtDateTime(create.data.expires_at)}; the patient types it into the capture agent)</span></p>
      )}
      {create.isError && <p role="alert" className="error">{String(create.error)}</p>}
    </section>
  );
}
