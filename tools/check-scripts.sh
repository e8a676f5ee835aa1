#!/usr/bin/env bash
# Checks every shell script of the project without its long work: each
# parses (`bash -n`) and passes `shellcheck -S error` (following what it
# sources), and each that has a dry mode (DRY=1: check the set-up, print
# what it would do) runs it. tools/test.sh calls this before the suite.
#   tools/check-scripts.sh
set -euo pipefail
cd "$(dirname "$0")/.."
command -v shellcheck >/dev/null || { echo "needs shellcheck (tools/setup.sh --lint)" >&2; exit 1; }
scripts=(.ci/run tools/*.sh tools/liggghts/*.sh)
status=0
for f in "${scripts[@]}"; do
  [ -f "$f" ] || continue
  bash -n "$f" || { echo "check-scripts: $f does not parse" >&2; status=1; }
  shellcheck -S error -x "$f" || { echo "check-scripts: $f: shellcheck errors" >&2; status=1; }
done
# The dry modes: each must exit 0 on a clean checkout.
for f in tools/*.sh; do
  [ "$f" = tools/check-scripts.sh ] && continue
  grep -q 'DRY:-' "$f" || continue
  if ! out=$(DRY=1 "$f" 2>&1); then
    echo "check-scripts: DRY=1 $f failed:" >&2
    echo "$out" >&2
    status=1
  fi
done
[ "$status" -eq 0 ] && echo "check-scripts: ${#scripts[@]} scripts parse and pass shellcheck -S error; the dry modes ran"
exit "$status"
