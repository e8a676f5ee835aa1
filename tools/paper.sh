#!/usr/bin/env bash
# The paper's whole study on this machine: pack the Table 1 bed, run the
# three discharge rates to 200 s, and compare them (Table 2, fundamentals,
# regimes). About 6 h a rate on 2 cores (docs/performance.md). Each run
# resumes from its own checkpoint when the script is started again.
#   tools/paper.sh                       UNTIL=200 FROM=100 OUT=runs/paper
#   UNTIL=2 FROM=0.5 tools/paper.sh      a short check of the pipeline
set -euo pipefail
cd "$(dirname "$0")/.."
./tools/setup.sh
cargo build --release --locked --bins
BIN=./target/release
OUT=${OUT:-runs/paper}
UNTIL=${UNTIL:-200}
FROM=${FROM:-100}
mkdir -p "$OUT"
[ -f "$OUT/pack.h5" ] || "$BIN/silo" pack inputs/paper.yaml -o "$OUT/pack.h5"
for rate in 600 1200 6000; do
  dir="$OUT/r$rate"
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN/silo" run --restart "$dir/checkpoint.h5" --until "$UNTIL"
  else
    "$BIN/silo" run --restart "$OUT/pack.h5" --rate "$rate" --until "$UNTIL" -o "$dir"
  fi
  "$BIN/silo-tools" spectra "$dir/log.csv" --from "$FROM" --plots "$dir/plots" > "$dir/spectra.txt"
done
"$BIN/silo-tools" compare "$OUT"/r600/log.csv "$OUT"/r1200/log.csv "$OUT"/r6000/log.csv --from "$FROM" | tee "$OUT/compare.txt"
