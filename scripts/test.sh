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
# two workers (pytest-xdist; PE_ROS_TEST_WORKERS=0 runs in one process, at most 8): the
# live tests mostly wait on simulated time and DDS, so a second worker fills the idle core.
# Whole files go to one worker (--dist loadfile): a module's fixtures are computed once.
workers="${PE_ROS_TEST_WORKERS:-2}"
if [ "$workers" -gt 8 ]; then workers=8; fi
parallel=()
if [ "$workers" -gt 0 ]; then parallel=(-n "$workers" --dist loadfile); fi
exec "$ROOT/.venv/bin/python" -m pytest -q "${parallel[@]}" "$@"
