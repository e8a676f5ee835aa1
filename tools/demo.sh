#!/usr/bin/env bash
# The main job on the small default input: pack the demo bed, run a short
# production at 6000 particles/min, and analyse it (spectra, events,
# velocity fields). A few minutes on 2 cores. Output in runs/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
./tools/setup.sh
cargo build --release --locked --bins
OUT=${OUT:-runs/demo}
UNTIL=${UNTIL:-3}
BIN=./target/release
mkdir -p "$OUT"
"$BIN/silo" pack inputs/demo.yaml -o "$OUT/pack.h5"
# A demo is scratch: a second demo replaces the first (--overwrite).
"$BIN/silo" run --restart "$OUT/pack.h5" --rate 6000 --until "$UNTIL" -o "$OUT/r6000" --overwrite
"$BIN/silo" info "$OUT/r6000/checkpoint.h5"
"$BIN/silo-tools" spectra "$OUT/r6000/log.csv" --from 1 --plots "$OUT/r6000/plots"
"$BIN/silo-tools" events "$OUT/r6000/log.csv" --from 1
"$BIN/silo-tools" field "$OUT/r6000/frames.h5" --time 2 --time 2.5 -o "$OUT/r6000/field"
echo "done: plots in $OUT/r6000/plots and $OUT/r6000/field, frames for ParaView in $OUT/r6000/frames.xmf"
