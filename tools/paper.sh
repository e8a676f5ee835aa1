#!/usr/bin/env bash
# The paper's whole study on the local machine: pack the Table 1 bed, run the
# three discharge rates to 200 s, and compare them (Table 2, fundamentals,
# regimes, error bars). Each run resumes from its own checkpoint when the
# script is started again; a finished run is a no-op.
#
#   tools/paper.sh                 UNTIL=200 FROM=100 OUT=/var/tmp/silo-paper
#   JOBS=2 tools/paper.sh          two rates at a time, one thread each
#   UNTIL=0.3 FROM=0.05 tools/paper.sh      a short check of the pipeline
#
# OUT defaults to a folder outside the work tree, so that a new checkout does
# not wipe weeks of runs. JOBS runs that many rates side by side with
# THREADS = cores / JOBS threads each: with recirculation two 1-thread runs
# made more particle-steps per second together than one 2-thread run on the
# AMD EPYC (Zen 5) of docs/performance.md, "The paper's study". RATES picks
# the rates and their order (default "600 1200 6000"; the first JOBS start
# at once, the next as a slot frees),
# INPUT the bed (default inputs/paper.yaml), BIN a fixed silo binary (a run
# resumed over days or on another machine must not pick up a rebuild;
# silo-tools beside it).
#   BIN=/var/tmp/silo-paper/silo.bin RATES="600 6000 1200" JOBS=2 tools/paper.sh
# DT runs the study at another time step than the input's (the paper's
# 1e-5 s): each rate starts from the pack with `--set time.dt=$DT`, checked
# against the stability bound and printed on the run's first line
# (docs/accuracy.md says which step holds for which observable). PACK
# starts from a packed bed made before (default $OUT/pack.h5, packed when
# absent), e.g. the reproduction's own:
#   DT=1e-4 PACK=/var/tmp/pack.h5 OUT=/var/tmp/silo-dt1e-4 JOBS=2 tools/paper.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/cases.sh
silo_binaries
OUT=${OUT:-/var/tmp/silo-paper}
UNTIL=${UNTIL:-200}
FROM=${FROM:-100}
JOBS=${JOBS:-1}
RATES=${RATES:-600 1200 6000}
INPUT=${INPUT:-inputs/paper.yaml}
DT=${DT:-}
step=()
[ -z "$DT" ] || step=(--set "time.dt=$DT")
cores=$(nproc)
THREADS=${THREADS:-$(( cores / JOBS > 0 ? cores / JOBS : 1 ))}
mkdir -p "$OUT"
PACK=${PACK:-$OUT/pack.h5}
[ -f "$PACK" ] || "$BIN" --threads "$cores" pack "$INPUT" -o "$PACK"

one_rate() {
  local rate=$1 dir="$OUT/r$1"
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN" --threads "$THREADS" run --restart "$dir/checkpoint.h5" -o "$dir" --until "$UNTIL"
  else
    "$BIN" --threads "$THREADS" run --restart "$PACK" --rate "$rate" "${step[@]}" --until "$UNTIL" -o "$dir"
  fi
  "$TOOLS" spectra "$dir/log.csv" --from "$FROM" --plots "$dir/plots" > "$dir/spectra.txt"
}

pids=()
status=0
for rate in $RATES; do
  one_rate "$rate" > "$OUT/r$rate.out" 2>&1 &
  pids+=($!)
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || status=$?; done
done
for p in "${pids[@]}"; do wait "$p" || status=$?; done
if [ "$status" -ne 0 ]; then
  echo "a rate failed (exit $status); see $OUT/r*.out" >&2
  exit "$status"
fi
logs=()
for rate in $RATES; do logs+=("$OUT/r$rate/log.csv"); done
"$TOOLS" compare "${logs[@]}" --from "$FROM" | tee "$OUT/compare.txt"
"$TOOLS" compare "${logs[@]}" --from "$FROM" --json > "$OUT/compare.json"
