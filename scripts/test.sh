#!/usr/bin/env bash
# Run every test (package unit tests under src/*/test and the cross-package tests under tests/)
# against the built workspace. pytest's exit code 5 ("no tests collected") is a failure.
set -uo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
# shellcheck disable=SC1091
source env.sh
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests: failing" >&2
  exit 1
fi
exit "$rc"
