#!/usr/bin/env bash
# The speed-against-error study (docs/accuracy.md): the paper's rates from
# one packed bed at other time steps than the paper's 1e-5 s, JOBS runs at a
# time on one thread each. Every run resumes from its own checkpoint when
# the script is started again (a finished one is a no-op), and appends its
# wall time (start, end, simulated t reached, host CPU) to DIR/wall.txt.
#
#   PACK=/var/tmp/pack.h5 OUT=/var/tmp/silo-dt JOBS=2 tools/paper-dt.sh
#   CASES="1e-4:6000 2e-4:6000" tools/paper-dt.sh     dt:rate pairs, in order
#
# CASES defaults to every DTS (default "1e-4 5e-5") at every RATES (default
# "6000 600 1200"); runs go to OUT/dtDT/rRATE. PACK defaults to
# OUT/pack.h5, packed from INPUT (inputs/paper.yaml) when absent; BIN a fixed
# silo binary (a study that runs for days must not pick up a rebuild).
# DRY=1 checks the set-up (binary, pack, cases) and prints the runs it would
# start, without running them.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/cases.sh
silo_binaries
OUT=${OUT:-/var/tmp/silo-dt}
UNTIL=${UNTIL:-200}
JOBS=${JOBS:-2}
INPUT=${INPUT:-inputs/paper.yaml}
DTS=${DTS:-1e-4 5e-5}
RATES=${RATES:-6000 600 1200}
PACK=${PACK:-$OUT/pack.h5}
if [ -z "${CASES:-}" ]; then
  CASES=""
  for dt in $DTS; do for rate in $RATES; do CASES+="$dt:$rate "; done; done
fi
for c in $CASES; do
  case $c in
    *:*) ;;
    *) echo "paper-dt.sh: case '$c' is not dt:rate" >&2; exit 2 ;;
  esac
done
if [ -n "${DRY:-}" ]; then
  "$BIN" --version >/dev/null
  [ -f "$PACK" ] || echo "would pack $INPUT into $PACK"
  for c in $CASES; do echo "would run dt=${c%%:*} at ${c#*:}/min to $UNTIL s in $OUT/dt${c%%:*}/r${c#*:}"; done
  exit 0
fi
mkdir -p "$OUT"
[ -f "$PACK" ] || "$BIN" --threads "$(nproc)" pack "$INPUT" -o "$PACK"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')

one_case() {
  local dt=$1 rate=$2 dir="$OUT/dt$1/r$2" start
  mkdir -p "$dir"
  start=$(date +%s)
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN" --threads 1 run --restart "$dir/checkpoint.h5" -o "$dir" --until "$UNTIL"
  else
    "$BIN" --threads 1 run --restart "$PACK" --rate "$rate" --set "time.dt=$dt" --until "$UNTIL" -o "$dir"
  fi
  echo "$start $(date +%s) $(tail -n 1 "$dir/log.csv" | cut -d, -f1) $cpu" >> "$dir/wall.txt"
}

status=0
for c in $CASES; do
  dt=${c%%:*} rate=${c#*:}
  mkdir -p "$OUT/dt$dt"
  one_case "$dt" "$rate" > "$OUT/dt$dt/r$rate.out" 2>&1 &
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || status=$?; done
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || status=$?; done
[ "$status" -eq 0 ] || { echo "a case failed (exit $status); see $OUT/dt*/r*.out" >&2; exit "$status"; }
