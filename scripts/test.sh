#!/usr/bin/env bash
# THE test command (README, .ci/run): installs what is missing, builds, runs every test.
# Exits non-zero when anything fails. ctest prints the closing summary.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

start=$(date +%s)
bash scripts/install-deps.sh
bash scripts/build.sh -DDGCS_BUILD_TESTS=ON
echo "test.sh: built in $(( $(date +%s) - start )) s; running the tests"
ctest --test-dir "${DGCS_BUILD_DIR:-build}" --output-on-failure --no-tests=error -j2
echo "test.sh: all tests passed, $(( $(date +%s) - start )) s in all"
