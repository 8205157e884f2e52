#!/usr/bin/env bash
# Install the app's requirements and start the Streamlit dashboard.
# Usage: bash scripts/setup_app.sh [streamlit run args...], e.g. --server.port 8502
set -euo pipefail
cd "$(dirname "$0")/.."

python -m pip install -r requirements.txt
exec python -m streamlit run app.py "$@"
