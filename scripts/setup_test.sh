#!/usr/bin/env bash
# Install everything the tests need on a fresh Debian machine (run as root), then run pytest.
# Usage: bash scripts/setup_test.sh [pytest args...]
# Exit code: pytest's, except that "no tests collected" (5) counts as a failure (1).
set -euo pipefail
cd "$(dirname "$0")/.."

# Playwright browser tests and Kaleido figure export use the system chromium;
# browsers that playwright would download cannot be fetched here. apt installs it in the background
# while the Python packages install.
apt_pid=""
apt_log="$(mktemp)"
if ! command -v chromium >/dev/null 2>&1; then
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    (
        export DEBIAN_FRONTEND=noninteractive
        $sudo apt-get update && $sudo apt-get install -y chromium
    ) >"$apt_log" 2>&1 &
    apt_pid=$!
fi

# The Python packages, with uv (from PyPI) into this python: on a fresh machine pip took 142 s (115 s of CPU)
# for requirements-dev.txt, uv 7 s. If uv cannot be had, pip installs them.
if python -m pip install --disable-pip-version-check -q "uv>=0.9,<1" &&
    python -m uv pip install --python "$(python -c 'import sys; print(sys.executable)')" -r requirements-dev.txt; then
    :
else
    echo "setup_test.sh: uv did not install the requirements; installing them with pip" >&2
    python -m pip install -r requirements-dev.txt
fi

if [ -n "$apt_pid" ]; then
    if ! wait "$apt_pid"; then
        cat "$apt_log" >&2
        echo "setup_test.sh: apt-get could not install chromium" >&2
        exit 1
    fi
fi
rm -f "$apt_log"

# Two workers (pytest-xdist): one core's worth of browser drawing waits on the other core's server, so
# the run takes about half the time of one process. PYTEST_WORKERS=0 runs in this process.
status=0
python -m pytest -n "${PYTEST_WORKERS:-2}" --dist loadgroup "$@" || status=$?
if [ "$status" -eq 5 ]; then
    echo "setup_test.sh: pytest collected no tests; treating that as a failure" >&2
    exit 1
fi
exit "$status"
