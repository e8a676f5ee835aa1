#!/usr/bin/env bash
# The declared pipeline's verdicts and the sensitivity map, from the
# committed logs (docs/reproduction/data/rNNN.csv.xz), into
# docs/reproduction/data and docs/reproduction:
#   - declared.args / .json / .txt: `silo-tools compare --pipeline
#     inputs/paper-pipeline.yaml --reference inputs/paper-reference.yaml`,
#     every verdict of docs/reproduction.md, with the detection powers and
#     the slow/fast contrast;
#   - sensitivity.args / .json / .txt and sensitivity.png: `silo-tools
#     sensitivity`, Table 2 and the lines under every sampling interval
#     (1 ms to 0.3 s), point samples and block means, and each difference.
# tests/reproduction.rs recomputes both JSON files.
#   tools/pipeline-data.sh
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."
command -v xz >/dev/null || { echo "needs xz (apt-get install xz-utils)" >&2; exit 1; }
cargo build --release --locked --bins
DATA=docs/reproduction/data
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
plain=()
for f in "$DATA"/r*.csv.xz; do
  out="$tmp/$(basename "$f" .xz)"
  xz -dc "$f" > "$out"
  plain+=("$out")
done
[ ${#plain[@]} -gt 0 ] || { echo "no logs $DATA/r*.csv.xz" >&2; exit 1; }
declared=(--pipeline inputs/paper-pipeline.yaml --reference inputs/paper-reference.yaml)
printf '%s\n' "${declared[@]}" > "$DATA/declared.args"
printf '%s\n' "${declared[@]}" > "$DATA/sensitivity.args"
tools=./target/release/silo-tools
"$tools" compare "${plain[@]}" "${declared[@]}" --json > "$DATA/declared.json"
"$tools" compare "${plain[@]}" "${declared[@]}" > "$DATA/declared.txt"
"$tools" sensitivity "${plain[@]}" "${declared[@]}" --json > "$DATA/sensitivity.json"
"$tools" sensitivity "${plain[@]}" "${declared[@]}" --plot docs/reproduction/sensitivity.png > "$DATA/sensitivity.txt"
sed -i "s|$tmp/||g" "$DATA"/declared.json "$DATA"/declared.txt "$DATA"/sensitivity.json "$DATA"/sensitivity.txt
ls -l "$DATA"/declared.* "$DATA"/sensitivity.* docs/reproduction/sensitivity.png
