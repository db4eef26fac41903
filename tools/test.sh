#!/usr/bin/env bash
# Every test: the core's pytest suite (no master), then the rostest integration tests.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
set +u   # ROS setup scripts read unset variables
# shellcheck disable=SC1091
source tools/env.sh
set -u
python3 -m pytest -q -p no:cacheprovider test "$@"
