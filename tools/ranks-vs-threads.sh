#!/usr/bin/env bash
# Production on MPI ranks against threads, alternating rounds, from one
# checkpoint: `mpirun -n 2 silo --threads 1 run`, `silo --threads 2 run
# --sum-order canonical` (the same bits) and `silo --threads 2 run` (the
# default list order). Prints each round's particle-steps/s and the
# ranks' exchange report, then the medians, and checks that the ranks'
# log matches the canonical threads' (but for the neighbour-build count,
# which each rank keeps for its own lists).
#
#   tools/ranks-vs-threads.sh CHECKPOINT UNTIL [ROUNDS]     (default 5 rounds)
#   PAUSE='silo.bin --threads 1 run' tools/ranks-vs-threads.sh ...
#       SIGSTOP the processes matching PAUSE for the timings (resumed at exit)
#
#   BEFORE=/path/to/older/silo tools/ranks-vs-threads.sh ...
#       adds the ranks of that build as a fourth column (before/after)
#
# Needs the `mpi` build (`cargo build --release --features mpi`); BIN picks
# another binary, OUT the scratch folder (default /var/tmp/silo-ranks-vs-threads).
set -euo pipefail
without_rebuilds() {
  awk -F, -v OFS=, '/^#/ {next} !c {for (i = 1; i <= NF; i++) if ($i == "rebuilds") c = i}
    {$c = ""; print}' "$1"
}
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n 2,19p "$0"; exit 2; }
CK=$1 UNTIL=$2 ROUNDS=${3:-5}
BIN=${BIN:-$PWD/target/release/silo}
OUT=${OUT:-/var/tmp/silo-ranks-vs-threads}
mkdir -p "$OUT"
pids=
if [ -n "${PAUSE:-}" ]; then
  pids=$(pgrep -f "$PAUSE" | tr '\n' ' ' || true)
  [ -n "$pids" ] && kill -STOP $pids
fi
trap '[ -n "$pids" ] && kill -CONT $pids' EXIT
speed() { grep -o "at [0-9.e+]* particle-steps/s" | tail -1 | awk '{print $2}'; }
declare -A all
for round in $(seq 1 "$ROUNDS"); do
  for who in ranks canonical list ${BEFORE:+before}; do
    rm -rf "$OUT/$who"
    case $who in
      ranks) out=$(mpirun --oversubscribe --allow-run-as-root -n 2 "$BIN" --threads 1 run --restart "$CK" --until "$UNTIL" -o "$OUT/$who" 2>&1) ;;
      before) out=$(mpirun --oversubscribe --allow-run-as-root -n 2 "$BEFORE" --threads 1 run --restart "$CK" --until "$UNTIL" -o "$OUT/$who" 2>&1) ;;
      canonical) out=$("$BIN" --threads 2 run --sum-order canonical --restart "$CK" --until "$UNTIL" -o "$OUT/$who" 2>&1) ;;
      list) out=$("$BIN" --threads 2 run --restart "$CK" --until "$UNTIL" -o "$OUT/$who" 2>&1) ;;
    esac
    v=$(echo "$out" | speed)
    all[$who]="${all[$who]:-} $v"
    echo "round $round $who $v $(echo "$out" | grep -o 'per rank [0-9.]* s in ghost updates.*' || true)"
  done
  # Each rank builds its own lists when it needs to: the neighbour-build
  # count (column `rebuilds`) is bookkeeping, not physics.
  if ! cmp -s <(without_rebuilds "$OUT/ranks/log.csv") <(without_rebuilds "$OUT/canonical/log.csv"); then
    echo "round $round: the ranks' log differs from the canonical threads'" >&2
    exit 1
  fi
done
median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
r=$(echo "${all[ranks]}" | median); c=$(echo "${all[canonical]}" | median); l=$(echo "${all[list]}" | median)
echo "medians: ranks $r, 2 threads canonical $c, 2 threads list $l; ranks/canonical $(awk "BEGIN{printf \"%.2f\", $r/$c}"), ranks/list $(awk "BEGIN{printf \"%.2f\", $r/$l}")"
if [ -n "${BEFORE:-}" ]; then
  b=$(echo "${all[before]}" | median)
  echo "medians: ranks of $BEFORE $b; ranks/before $(awk "BEGIN{printf \"%.2f\", $r/$b}"), before/canonical $(awk "BEGIN{printf \"%.2f\", $b/$c}")"
fi
