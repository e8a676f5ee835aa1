#!/usr/bin/env bash
# What moves the paper's figures: the modelling choices the paper leaves
# open (issue 18, item 4), one at a time, on the Table 1 bed at one rate.
# Each case packs inputs/paper.yaml with its changes (`silo pack --set`,
# seed 1 like the main runs), runs to UNTIL, resumes from its checkpoint
# when started again, and gets its spectra; `silo-tools compare` puts all
# cases (and REF, the main run's log, when given) side by side.
#
#   tools/paper-sensitivity.sh     RATE=6000 UNTIL=25 FROM=5 JOBS=2 OUT=/var/tmp/silo-sensitivity
#   REF=/var/tmp/silo-paper/r6000/log.csv tools/paper-sensitivity.sh
#   CASES="wall-mu-0.15:material.wall_friction=0.15 zone-2d:discharge.zone_height=0.024" ...
#   BIN=/path/to/silo ...          a fixed binary (a long job must not pick up a rebuild)
#   BRANCH=ck.h5 UNTIL=137.6 FROM=120.6 REF=.../r6000/log.csv tools/paper-sensitivity.sh
#                                  branches of a stored run instead of new packs
#
# With BRANCH (a checkpoint of the main run in its stationary part), each
# case is `silo run --restart $BRANCH --set ...` into its own folder: the
# same developed bed with one choice changed, beside the main run over the
# same stretch of time (REF), with no packing transient; FROM should leave
# out the branch's first seconds (a step change in the wall friction sets
# the bed sliding). The default cases are then those a branch can change
# (not the density or the sphere count, which the state holds).
#
# A case is NAME:FIELD=VALUE[,FIELD=VALUE...]. The default cases: the
# density (2500 kg/m3 is inferred, not given: spec 7), the wall friction
# (the paper gives one friction coefficient), the height of the orifice
# zone spheres are removed from, and the bed's starting height (fewer
# spheres). The velocity fundamental at 6000/min needs about 20 s after the
# first few seconds, hence UNTIL=25, FROM=5.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-/var/tmp/silo-sensitivity}
RATE=${RATE:-6000}
UNTIL=${UNTIL:-25}
FROM=${FROM:-5}
JOBS=${JOBS:-2}
THREADS=${THREADS:-1}
INPUT=${INPUT:-inputs/paper.yaml}
if [ -n "${BRANCH:-}" ]; then
  [ -f "$BRANCH" ] || { echo "BRANCH=$BRANCH: no such checkpoint" >&2; exit 2; }
  CASES=${CASES:-wall-mu-0.15:material.wall_friction=0.15 wall-mu-0.5:material.wall_friction=0.5 zone-2d:discharge.zone_height=0.024}
else
  CASES=${CASES:-density-1500:particles.density=1500 density-3500:particles.density=3500 wall-mu-0.15:material.wall_friction=0.15 wall-mu-0.5:material.wall_friction=0.5 zone-2d:discharge.zone_height=0.024 count-0.9:particles.count=13689}
fi
source tools/cases.sh
silo_binaries
mkdir -p "$OUT"

pids=()
status=0
names=()
for c in $CASES; do
  case $c in
    *:*=*) ;;
    *) echo "case '$c': expected NAME:FIELD=VALUE[,FIELD=VALUE...]" >&2; exit 2 ;;
  esac
  names+=("${c%%:*}")
  sets=()
  IFS=, read -r -a changes <<< "${c#*:}"
  for p in "${changes[@]}"; do sets+=(--set "$p"); done
  if [ -n "${BRANCH:-}" ]; then
    branch_case "$OUT/${c%%:*}" "${sets[@]}" > "$OUT/${c%%:*}.out" 2>&1 &
  else
    run_case "$OUT/${c%%:*}" "${sets[@]}" > "$OUT/${c%%:*}.out" 2>&1 &
  fi
  pids+=($!)
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || status=$?; done
done
for p in "${pids[@]}"; do wait "$p" || status=$?; done
if [ "$status" -ne 0 ]; then
  echo "a case failed (exit $status); see $OUT/*.out" >&2
  exit "$status"
fi
logs=() labels=()
if [ -n "${REF:-}" ]; then logs+=("$REF"); labels+=(reference); fi
for n in "${names[@]}"; do logs+=("$OUT/$n/log.csv"); labels+=("$n"); done
compare_cases "$OUT" "$(IFS=,; echo "${labels[*]}")" "${logs[@]}"
