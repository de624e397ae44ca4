#!/usr/bin/env bash
# Run the test suite: `./run-tests.sh [pytest args]`.
# Sets the workspace up first if needed (./setup.sh --no-run is quick when nothing changed).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$ROOT/setup.sh" --no-run
set +u; source "$ROOT/env.sh"; set -u
cd "$ROOT"
exec python -m pytest "$@"
