#!/usr/bin/env bash
# TeleGait developer entry point. Each command sets up what it needs on a fresh machine.
#   ./dev.sh demo   simulate a calibration and a session, run the pipeline, print a summary
#   ./dev.sh test   lint, then every test
set -euo pipefail
cd "$(dirname "$0")"

VENV=.venv
PY=${PYTHON:-python3}

setup() {
  if [ ! -x "$VENV/bin/python" ]; then
    echo "==> creating virtual environment in $VENV" >&2
    "$PY" -m venv "$VENV"
  fi
  # Reinstall only when the dependency declarations change.
  local stamp="$VENV/.telegait-deps"
  local want
  want=$(cat backend/pyproject.toml capture-agent/pyproject.toml | sha256sum | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    echo "==> installing TeleGait and its dependencies" >&2
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -e "backend[dev,server]" -e capture-agent
    echo "$want" > "$stamp"
  fi
}

cmd=${1:-}
shift || true
case "$cmd" in
  demo)
    setup
    exec "$VENV/bin/telegait" demo "$@"
    ;;
  test)
    setup
    echo "==> ruff" >&2
    "$VENV/bin/ruff" check backend capture-agent tests bench
    "$VENV/bin/ruff" format --check backend capture-agent tests bench
    echo "==> pytest" >&2
    exec "$VENV/bin/python" -m pytest "$@"
    ;;
  *)
    echo "usage: ./dev.sh demo | test [pytest args]" >&2
    exit 2
    ;;
esac
