#!/usr/bin/env bash
# Example SLURM batch script: a long `silo run` that checkpoints before the
# job's time limit and resubmits itself until the target time is reached.
#
#   sbatch tools/silo-slurm.sh pack.h5 runs/r600 600 200
#
# SLURM sends SIGUSR1 120 s before the limit (--signal below); silo then
# finishes the current step, writes runs/.../checkpoint.h5 atomically and
# exits 0. The next job resumes from that checkpoint: the log and frames are
# appended with no gap and no duplicate, bit-identical to one long run.
#SBATCH --job-name=silo
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --signal=B:USR1@120
#SBATCH --output=silo-%j.log
set -euo pipefail

PACK=${1:?packed bed (silo pack output)}
OUT=${2:?output directory}
RATE=${3:-600}
UNTIL=${4:-200}
SILO=${SILO:-silo}

if [ -f "$OUT/checkpoint.h5" ]; then
  START="$OUT/checkpoint.h5"
  RATE_ARG=()
else
  START="$PACK"
  RATE_ARG=(--rate "$RATE")
fi

# Run in the background so the batch shell can pass SIGUSR1 on to silo.
"$SILO" --threads "${SLURM_CPUS_PER_TASK:-0}" run --restart "$START" -o "$OUT" \
  "${RATE_ARG[@]}" --until "$UNTIL" &
pid=$!
trap 'kill -USR1 "$pid" 2>/dev/null' USR1 TERM
status=0
wait "$pid" || status=$?
# A trapped signal interrupts `wait`: wait again for silo to finish writing.
if kill -0 "$pid" 2>/dev/null; then wait "$pid" || status=$?; fi
[ "$status" -eq 0 ] || { echo "silo failed with exit code $status" >&2; exit "$status"; }

info=$("$SILO" info "$OUT/checkpoint.h5")
t=$(awk '$1 == "time" {print $2}' <<<"$info")
dt=$(awk '$1 == "dt" {print $2}' <<<"$info")
# silo's own rule: a run ends at the step nearest --until, so it is done
# once its time is within half a step of it.
if awk -v t="$t" -v u="$UNTIL" -v dt="$dt" 'BEGIN {exit !(t < u - 0.5 * dt)}'; then
  echo "reached t = $t s of $UNTIL s: resubmitting"
  sbatch "$0" "$PACK" "$OUT" "$RATE" "$UNTIL"
else
  echo "done: t = $t s"
fi
