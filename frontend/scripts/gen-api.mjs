// Dumps the service's OpenAPI (create_app().openapi(), no server needed) and generates
// src/api/schema.d.ts with openapi-typescript. Python: $PYTHON or ../.venv/bin/python.
import { execFileSync } from "node:child_process";
import { existsSync, mkdtempSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";

const root = resolve(import.meta.dirname, "..");
const venvPy = resolve(root, "../.venv/bin/python");
const python = process.env.PYTHON ?? (existsSync(venvPy) ? venvPy : "python3");
const dataDir = mkdtempSync(join(tmpdir(), "telegait-openapi-"));
const code = [
  "import json, sys",
  "from telegait.server.main import create_app",
  "sys.stdout.write(json.dumps(create_app().openapi(), indent=1))",
].join("\n");
const spec = execFileSync(python, ["-c", code], {
  env: { ...process.env, TELEGAIT_DATA_DIR: dataDir, TELEGAIT_SERVER__ENVIRONMENT: "test" },
  maxBuffer: 64 * 1024 * 1024,
});
const specPath = join(dataDir, "openapi.json");
writeFileSync(specPath, spec);
execFileSync(join(root, "node_modules/.bin/openapi-typescript"),
  [specPath, "-o", join(root, "src/api/schema.d.ts")], { stdio: "inherit" });
