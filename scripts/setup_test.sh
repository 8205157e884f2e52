#!/usr/bin/env bash
# Install everything the tests need on a fresh Debian machine (run as root), then run pytest.
# Usage: bash scripts/setup_test.sh [pytest args...]
# Exit code: pytest's, except that "no tests collected" (5) counts as a failure (1).
set -euo pipefail
cd "$(dirname "$0")/.."

# Playwright browser tests and Kaleido figure export use the system chromium;
# browsers that playwright would download cannot be fetched here.
if ! command -v chromium >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    $sudo apt-get update
    $sudo apt-get install -y chromium
fi

python -m pip install -r requirements-dev.txt

# Two workers (pytest-xdist): one core's worth of browser drawing waits on the other core's server, so
# the run takes about half the time of one process. PYTEST_WORKERS=0 runs in this process.
status=0
python -m pytest -n "${PYTEST_WORKERS:-2}" --dist loadgroup "$@" || status=$?
if [ "$status" -eq 5 ]; then
    echo "setup_test.sh: pytest collected no tests; treating that as a failure" >&2
    exit 1
fi
exit "$status"
