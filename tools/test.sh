#!/usr/bin/env bash
# Every test: the rostest integration tests (each starts and stops its own master), then
# the pytest suite, whose summary is the closing line. TIER=rostest, core, master or netns
# runs one tier alone (setup.cfg says what each is; default: all). Arguments go to pytest.
set -uo pipefail
tier=${TIER:-all}
case "$tier" in
  all|rostest|core|master|netns) ;;
  *) echo "tools/test.sh: unknown TIER '$tier' (all, rostest, core, master or netns)" >&2
     exit 2 ;;
esac
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
set +u   # ROS setup scripts read unset variables
# shellcheck disable=SC1091
source tools/env.sh
set -u
failed=()
total=0
if [ "$tier" = all ] || [ "$tier" = rostest ]; then
  # Recordings the openni2 rostest plays through libOpenNI2, made here by where_record_oni.
  oni_psn=.ws/fixtures/oni_psn
  echo "== where_record_oni: $oni_psn"
  rm -rf "$oni_psn"
  where_record_oni --scenario test/scenarios/oni_psn.yaml -o "$oni_psn" > .ws/record_oni.log 2>&1 \
    || { tail -20 .ws/record_oni.log; failed+=("where_record_oni"); }
  for test_file in test/*.test; do
    name=$(basename "$test_file")
    total=$((total + 1))
    args=()
    [ "$name" = test_oni_psn.test ] && args=("oni_dir:=$root/$oni_psn")
    echo "== rostest $name"
    if ! rostest where_pkg "$name" "${args[@]}" > ".ws/rostest-${name%.test}.log" 2>&1; then
      failed+=("$name")
      tail -40 ".ws/rostest-${name%.test}.log"
    fi
    grep -E "RESULT|TESTS:|FAILURES:|ERRORS:" ".ws/rostest-${name%.test}.log" | sed 's/\x1b\[[0-9;]*m//g'
  done
  echo "rostest: $((total - ${#failed[@]})) of $total files passed ${failed[*]:+(failed: ${failed[*]})}"
fi
status=0
if [ "$tier" != rostest ]; then
  marks=()
  [ "$tier" = all ] || marks=(-m "$tier")
  python3 -m pytest -q -p no:cacheprovider test "${marks[@]}" "$@"
  status=$?
fi
[ ${#failed[@]} -eq 0 ] || status=1
exit $status
