#!/usr/bin/env bash
# The test suite: set up (first run only), then pytest. Each run uses its own ROS_DOMAIN_ID
# and localhost-only discovery (tests/conftest.py), so parallel runs do not see each other.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -k zermelo`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
bash "$ROOT/scripts/install_browser.sh"     # headless Chromium for the web viewer test
cd "$ROOT"
# one BLAS thread: small matrices only, and spinning OpenBLAS workers made tests on a loaded
# 2-core machine up to 80x slower (tests/conftest.py sets the same when pytest is run alone)
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" \
    MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
exec "$ROOT/.venv/bin/python" -m pytest -q "$@"
