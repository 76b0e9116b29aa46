import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { StrictMode } from "react";
import { createRoot } from "react-dom/client";
import { BrowserRouter, Navigate, Route, Routes, useLocation } from "react-router-dom";
import "./env";
import { Layout } from "./components/Layout";
import { LoginPage } from "./features/auth/LoginPage";
import { CaseloadPage } from "./features/caseload/CaseloadPage";
import { PatientPage } from "./features/patient/PatientPage";
import { ReportPage } from "./features/report/ReportPage";
import { ViewerPage } from "./features/viewer/ViewerPage";
import { AuthProvider, useAuth } from "./lib/auth";
import "./styles.css";

const queryClient = new QueryClient({
  defaultOptions: { queries: { retry: (n, e) => n < 2 && !(e as { status?: number }).status,
                               refetchOnWindowFocus: false } },
});

function RequireAuth({ children }: { children: React.ReactNode }) {
  const { session } = useAuth();
  const location = useLocation();
  if (!session) return <Navigate to="/login" replace state={{ from: location.pathname }} />;
  return <Layout>{children}</Layout>;
}

createRoot(document.getElementById("root")!).render(
  <StrictMode>
    <QueryClientProvider client={queryClient}>
      <BrowserRouter>
        <AuthProvider>
          <Routes>
            <Route path="/login" element={<LoginPage />} />
            <Route path="/" element={<RequireAuth><CaseloadPage /></RequireAuth>} />
            <Route path="/patients/:patientId" element={<RequireAuth><PatientPage /></RequireAuth>} />
            <Route path="/analyses/:analysisId" element={<RequireAuth><ReportPage /></RequireAuth>} />
            <Route path="/analyses/:analysisId/viewer" element={<RequireAuth><ViewerPage /></RequireAuth>} />
            <Route path="*" element={<Navigate to="/" replace />} />
          </Routes>
        </AuthProvider>
      </BrowserRouter>
    </QueryClientProvider>
  </StrictMode>,
);
