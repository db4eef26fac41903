#!/usr/bin/env bash
# Every test: the rostest integration tests (each starts and stops its own master), then
# the core's pytest suite (no master), whose summary is the closing line.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
set +u   # ROS setup scripts read unset variables
# shellcheck disable=SC1091
source tools/env.sh
set -u
failed=()
total=0
for test_file in test/*.test; do
  name=$(basename "$test_file")
  total=$((total + 1))
  echo "== rostest $name"
  if ! rostest where_pkg "$name" > ".ws/rostest-${name%.test}.log" 2>&1; then
    failed+=("$name")
    tail -40 ".ws/rostest-${name%.test}.log"
  fi
  grep -E "RESULT|TESTS:|FAILURES:|ERRORS:" ".ws/rostest-${name%.test}.log" | sed 's/\x1b\[[0-9;]*m//g'
done
echo "rostest: $((total - ${#failed[@]})) of $total files passed ${failed[*]:+(failed: ${failed[*]})}"
python3 -m pytest -q -p no:cacheprovider test "$@"
status=$?
[ ${#failed[@]} -eq 0 ] || status=1
exit $status
