#!/usr/bin/env bash
# The speed-against-error study (docs/accuracy.md): the paper's rates from
# one packed bed at other time steps than the paper's 1e-5 s, JOBS runs at a
# time on one thread each. Every run resumes from its own checkpoint when
# the script is started again (a finished one is a no-op), and appends its
# wall time (start, end, simulated t reached, host CPU) to DIR/wall.txt.
#
#   PACK=/var/tmp/pack.h5 OUT=/var/tmp/silo-dt JOBS=2 tools/paper-dt.sh
#   CASES="1e-4:6000 2e-4:6000" tools/paper-dt.sh     dt:rate pairs, in order
#   CASES="1e-4:6000:2 1e-4:600:2" tools/paper-dt.sh  dt:rate:seed, another pack
#
# CASES defaults to every DTS (default "1e-4 5e-5") at every RATES (default
# "6000 600 1200"); runs go to OUT/dtDT/rRATE. PACK defaults to
# OUT/pack.h5, packed from INPUT (inputs/paper.yaml) when absent. A case
# with a seed S (the realisation spread at one step) packs INPUT with
# `--seed S` into OUT/pack-sS.h5 once, on one thread before its run starts,
# and runs in OUT/dtDT/rRATE-sS. BIN a fixed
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
    *:*:*:*) echo "paper-dt.sh: case '$c' is not dt:rate or dt:rate:seed" >&2; exit 2 ;;
    *:*:*) [[ ${c##*:} =~ ^[0-9]+$ ]] || { echo "paper-dt.sh: case '$c': seed '${c##*:}' is not a whole number" >&2; exit 2; } ;;
    *:*) ;;
    *) echo "paper-dt.sh: case '$c' is not dt:rate or dt:rate:seed" >&2; exit 2 ;;
  esac
done
# case_fields CASE: dt, rate, seed (empty for the main pack), the run's
# folder and its pack.
case_fields() {
  IFS=: read -r dt rate seed <<< "$1"
  if [ -n "$seed" ]; then
    dir="$OUT/dt$dt/r$rate-s$seed" pack="$OUT/pack-s$seed.h5"
  else
    dir="$OUT/dt$dt/r$rate" pack="$PACK"
  fi
}
if [ -n "${DRY:-}" ]; then
  "$BIN" --version >/dev/null
  [ -f "$PACK" ] || echo "would pack $INPUT into $PACK"
  for c in $CASES; do
    case_fields "$c"
    [ -f "$pack" ] || echo "would pack $INPUT with seed $seed into $pack"
    echo "would run dt=$dt at $rate/min to $UNTIL s in $dir"
  done
  exit 0
fi
mkdir -p "$OUT"
[ -f "$PACK" ] || "$BIN" --threads "$(nproc)" pack "$INPUT" -o "$PACK"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')

one_case() {
  local dt=$1 rate=$2 dir=$3 pack=$4 start
  mkdir -p "$dir"
  start=$(date +%s)
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN" --threads 1 run --restart "$dir/checkpoint.h5" -o "$dir" --until "$UNTIL"
  else
    "$BIN" --threads 1 run --restart "$pack" --rate "$rate" --set "time.dt=$dt" --until "$UNTIL" -o "$dir"
  fi
  echo "$start $(date +%s) $(tail -n 1 "$dir/log.csv" | cut -d, -f1) $cpu" >> "$dir/wall.txt"
}

status=0
for c in $CASES; do
  case_fields "$c"
  mkdir -p "$OUT/dt$dt"
  # A seed's pack is made once, before its first run (a job of its own would
  # race the next case of the same seed for it); atomically, so a killed
  # pack is made again.
  if [ -n "$seed" ] && [ ! -f "$pack" ]; then
    "$BIN" --threads 1 pack "$INPUT" --seed "$seed" -o "$pack.part.h5" > "$pack.out" 2>&1
    mv "$pack.part.h5" "$pack"
  fi
  one_case "$dt" "$rate" "$dir" "$pack" > "$dir.out" 2>&1 &
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || status=$?; done
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || status=$?; done
[ "$status" -eq 0 ] || { echo "a case failed (exit $status); see $OUT/dt*/r*.out" >&2; exit "$status"; }
