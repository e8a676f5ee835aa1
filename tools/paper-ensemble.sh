#!/usr/bin/env bash
# The spread between runs: the paper's bed packed with other seeds and run
# at one rate, so that a figure of one run can be read against what another
# realisation of the same flow gives (issue 18, item 4). Each seed packs
# once and resumes from its checkpoint when started again; a finished seed
# is a no-op.
#
#   tools/paper-ensemble.sh        SEEDS="2 3" RATE=6000 UNTIL=30 OUT=/var/tmp/silo-ensemble
#   BIN=/path/to/silo tools/paper-ensemble.sh   a fixed binary (a long job must not
#                                              pick up a rebuild half way)
#   REF=/var/tmp/silo-paper/r6000/log.csv ...   the main run (seed 1) beside them
#
# The seeds run side by side, THREADS (default 1) threads each; with FROM
# (default 10) the spectra of each seed are written beside its log, and
# `silo-tools compare` of all of them to $OUT/compare.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/var/tmp/silo-ensemble}
SEEDS=${SEEDS:-2 3}
RATE=${RATE:-6000}
UNTIL=${UNTIL:-30}
FROM=${FROM:-10}
THREADS=${THREADS:-1}
INPUT=${INPUT:-inputs/paper.yaml}
source tools/cases.sh
silo_binaries
mkdir -p "$OUT"

pids=()
for seed in $SEEDS; do
  run_case "$OUT/s$seed" --seed "$seed" > "$OUT/s$seed.out" 2>&1 &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=$?; done
if [ "$status" -ne 0 ]; then
  echo "a seed failed (exit $status); see $OUT/s*.out" >&2
  exit "$status"
fi
logs=() labels=()
if [ -n "${REF:-}" ]; then logs+=("$REF"); labels+=("seed 1 (REF)"); fi
for seed in $SEEDS; do logs+=("$OUT/s$seed/log.csv"); labels+=("seed $seed"); done
compare_cases "$OUT" "$(IFS=,; echo "${labels[*]}")" "${logs[@]}"
