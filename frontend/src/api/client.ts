import createClient, { type Middleware } from "openapi-fetch";
import { env } from "../env";
import type { components, paths } from "./schema";

export type Schemas = components["schemas"];

/** An error answer of the API ({error, detail}) as a typed exception. */
export class ApiError extends Error {
  constructor(
    public readonly status: number,
    public readonly code: string,
    public readonly detail: unknown,
  ) {
    super(typeof detail === "string" ? detail : `${status} ${code}`);
  }
}

let token: string | null = null;
let onUnauthorized: () => void = () => {};

export function setToken(value: string | null): void {
  token = value;
}
export function getToken(): string | null {
  return token;
}
export function setUnauthorizedHandler(handler: () => void): void {
  onUnauthorized = handler;
}

const auth: Middleware = {
  onRequest({ request }) {
    if (token) request.headers.set("Authorization", `Bearer ${token}`);
    return request;
  },
  onResponse({ response, request }) {
    if (response.status === 401 && !request.url.endsWith("/auth/login")) onUnauthorized();
    return response;
  },
};

export const api = createClient<paths>({ baseUrl: env.apiBase });
api.use(auth);

/** The one place that turns openapi-fetch's {data, error, response} into data or ApiError. */
export async function unwrap<T>(
  call: Promise<{ data?: T; error?: unknown; response: Response }>,
): Promise<T> {
  const { data, error, response } = await call;
  if (error !== undefined || !response.ok) {
    const body = (error ?? {}) as { error?: string; detail?: unknown };
    throw new ApiError(response.status, body.error ?? "error", body.detail ?? response.statusText);
  }
  return data as T;
}

/** Authenticated download (exports need the bearer token, so a plain link cannot be used). */
export async function download(path: string, filename: string): Promise<void> {
  const r = await fetch(env.apiBase + path, { headers: { Authorization: `Bearer ${token}` } });
  if (!r.ok) throw new ApiError(r.status, "download_failed", await r.text());
  const url = URL.createObjectURL(await r.blob());
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
