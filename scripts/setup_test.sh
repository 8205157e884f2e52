#!/usr/bin/env bash
# Install everything the tests need on a fresh Debian machine (run as root), then run pytest.
# Usage: bash scripts/setup_test.sh [pytest args...]
# Exit code: pytest's, except that "no tests collected" (5) counts as a failure (1).
set -euo pipefail
cd "$(dirname "$0")/.."

# Playwright browser tests and Kaleido figure export use the system chromium; browsers that playwright would
# download cannot be fetched here. When it is missing, apt installs it in the background while the Python packages
# install and the tests that need no Chromium run (tests/conftest.py: RUN_BEFORE_CHROMIUM); every other test waits
# for the file that receives apt-get's exit code (WILLANS_CHROMIUM_INSTALL_STATUS, its log beside it).
apt_pid=""
if ! command -v chromium >/dev/null 2>&1; then
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
    status_dir="$(mktemp -d)"
    export WILLANS_CHROMIUM_INSTALL_STATUS="$status_dir/apt-status"
    (
        set +e
        export DEBIAN_FRONTEND=noninteractive
        $sudo apt-get update && $sudo apt-get install -y chromium
        code=$?
        echo "$code" >"$WILLANS_CHROMIUM_INSTALL_STATUS.tmp"
        mv "$WILLANS_CHROMIUM_INSTALL_STATUS.tmp" "$WILLANS_CHROMIUM_INSTALL_STATUS"
        exit "$code"
    ) >"$WILLANS_CHROMIUM_INSTALL_STATUS.log" 2>&1 &
    apt_pid=$!
fi

# The Python packages, with uv (from PyPI) into this python: on a fresh machine pip took 142 s (115 s of CPU)
# for requirements-dev.txt, uv 7 s. If uv cannot be had, pip installs them. uv compiles the bytecode as pip
# does (--compile-bytecode): without it, and with PYTHONDONTWRITEBYTECODE set, every process of the run compiled
# streamlit, pandas and plotly from source (1.6 -> 4.8 s to import them), about 110 s more CPU in all.
if python -m pip install --disable-pip-version-check -q "uv>=0.9,<1" &&
    python -m uv pip install --compile-bytecode --python "$(python -c 'import sys; print(sys.executable)')" \
        -r requirements-dev.txt; then
    :
else
    echo "setup_test.sh: uv did not install the requirements; installing them with pip" >&2
    python -m pip install -r requirements-dev.txt
fi

# Two workers (pytest-xdist): one core's worth of browser drawing waits on the other core's server, so
# the run takes about half the time of one process. PYTEST_WORKERS=0 runs in this process. The order of the
# tests is tests/conftest.py's (--no-loadscope-reorder keeps it).
status=0
python -m pytest -n "${PYTEST_WORKERS:-2}" --dist loadgroup --no-loadscope-reorder "$@" || status=$?
if [ -n "$apt_pid" ]; then
    if ! wait "$apt_pid"; then
        cat "$WILLANS_CHROMIUM_INSTALL_STATUS.log" >&2
        echo "setup_test.sh: apt-get could not install chromium" >&2
        exit 1
    fi
    rm -rf "$status_dir"
fi
if [ "$status" -eq 5 ]; then
    echo "setup_test.sh: pytest collected no tests; treating that as a failure" >&2
    exit 1
fi
exit "$status"
