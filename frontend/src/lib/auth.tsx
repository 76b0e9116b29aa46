import { useQueryClient } from "@tanstack/react-query";
import { createContext, useCallback, useContext, useEffect, useMemo, useState } from "react";
import { api, setToken, setUnauthorizedHandler, unwrap } from "../api/client";

type Stored = { token: string; expiresAt: string; email: string };
type Auth = {
  session: Stored | null;
  notice: string | null;
  login: (email: string, password: string) => Promise<void>;
  logout: (notice?: string) => Promise<void>;
};

const KEY = "telegait.session";
const AuthContext = createContext<Auth | null>(null);

function load(): Stored | null {
  try {
    const s = JSON.parse(sessionStorage.getItem(KEY) ?? "null") as Stored | null;
    if (s && new Date(s.expiresAt).getTime() > Date.now()) return s;
  } catch {
    /* a corrupt entry is a logged-out state */
  }
  sessionStorage.removeItem(KEY);
  return null;
}

export function AuthProvider({ children }: { children: React.ReactNode }) {
  const queryClient = useQueryClient();
  const [session, setSession] = useState<Stored | null>(() => {
    const s = load();
    setToken(s?.token ?? null);
    return s;
  });
  const [notice, setNotice] = useState<string | null>(null);

  const clear = useCallback(
    (message: string | null) => {
      sessionStorage.removeItem(KEY);
      setToken(null);
      setSession(null);
      setNotice(message);
      queryClient.clear();
    },
    [queryClient],
  );

  const logout = useCallback(
    async (message?: string) => {
      try {
        await api.POST("/api/v1/auth/logout");
      } catch {
        /* the token is dropped locally anyway */
      }
      clear(message ?? "You are logged out.");
    },
    [clear],
  );

  const login = useCallback(async (email: string, password: string) => {
    const t = await unwrap(api.POST("/api/v1/auth/login", { body: { email, password } }));
    const s = { token: t.access_token, expiresAt: t.expires_at, email };
    sessionStorage.setItem(KEY, JSON.stringify(s));
    setToken(s.token);
    setNotice(null);
    setSession(s);
  }, []);

  useEffect(() => {
    setUnauthorizedHandler(() => clear("Your session expired. Please log in again."));
  }, [clear]);

  useEffect(() => {
    if (!session) return;
    const ms = new Date(session.expiresAt).getTime() - Date.now();
    const timer = setTimeout(
      () => clear("Your session expired. Please log in again."),
      Math.max(0, Math.min(ms, 2 ** 31 - 1)),
    );
    return () => clearTimeout(timer);
  }, [session, clear]);

  const value = useMemo(() => ({ session, notice, login, logout }), [session, notice, login, logout]);
  return <AuthContext.Provider value={value}>{children}</AuthContext.Provider>;
}

export function useAuth(): Auth {
  const a = useContext(AuthContext);
  if (!a) throw new Error("useAuth outside AuthProvider");
  return a;
}
