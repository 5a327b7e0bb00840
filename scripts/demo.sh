#!/usr/bin/env bash
# The main job: run the paper's scenarios and write the report under runs/.
set -euo pipefail
top="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$top"
# shellcheck disable=SC1091
source env.sh
exec python -m finger_bringup.demo "$@"
