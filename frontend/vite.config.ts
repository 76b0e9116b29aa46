import react from "@vitejs/plugin-react";
import { defineConfig } from "vite";

// The API runs on :8000 in development (`telegait serve`); the build is served by it.
export default defineConfig({
  plugins: [react()],
  server: {
    proxy: { "/api": "http://127.0.0.1:8000" },
    fs: { allow: [".."] }, // the normative band JSON lives in backend/telegait/gait/data
  },
  build: { chunkSizeWarningLimit: 1200, sourcemap: false },
  test: { include: ["src/**/*.test.ts"] },
} as never);
