import { Link } from "react-router-dom";
import { useMe } from "../features/auth/api/getMe";
import { useAuth } from "../lib/auth";

export function Layout({ children }: { children: React.ReactNode }) {
  const { logout } = useAuth();
  const me = useMe();
  return (
    <>
      <a className="skip" href="#main">Skip to content</a>
      <header className="top no-print">
        <Link to="/" className="brand">TeleGait</Link>
        <nav aria-label="Main"><Link to="/">Caseload</Link></nav>
        <span className="who">{me.data ? `${me.data.name} (${me.data.role})` : ""}</span>
        <button onClick={() => void logout()}>Log out</button>
      </header>
      {children}
    </>
  );
}
