// Environment validated once at start-up (the dashboard is served by the API: same origin).
function read(): { apiBase: string; pollMs: number } {
  const apiBase = (import.meta.env.VITE_API_BASE as string | undefined) ?? "";
  if (apiBase && !/^https?:\/\//.test(apiBase)) {
    throw new Error(`VITE_API_BASE must be an http(s) URL, got ${apiBase}`);
  }
  const pollMs = Number(import.meta.env.VITE_POLL_MS ?? 2000);
  if (!Number.isFinite(pollMs) || pollMs < 200) throw new Error("VITE_POLL_MS must be >= 200");
  return { apiBase, pollMs };
}

export const env = read();
