#!/usr/bin/env bash
# Export the speed-against-error study (docs/accuracy.md, "Speed against
# error on the paper's study") into docs/accuracy/data, so that anyone can
# re-check its table:
#   - per finished run (its log reaches UNTIL), the log columns t,
#     mean_force, mean_speed, contacts_pp, contacts_wall, max_overlap_d and
#     removed at the full 1 ms with the header comments, xz-compressed
#     (dtDT-rRATE.csv.xz); the reference runs at the paper's 1e-5 s from
#     the reproduction's full logs (REF/rRATE-log.csv.xz);
#   - steps.args, the silo-tools steps options, and steps.json and
#     steps.txt, what they give; tests/accuracy_data.rs recomputes
#     steps.json from the logs;
#   - wall.txt: each run's wall time and CPU (from its wall.txt);
#   - with WALL=OUT/wall-projected.txt (tools/steps-bench.sh on quiet
#     cores), that file as data/wall-projected.txt, and from it (or the one
#     already committed) the figure docs/accuracy/steps.png: the study's
#     wall time at each step against its largest |z|.
#
#   RUNS=/var/tmp/silo-dt tools/accuracy-data.sh [steps options...]
#   BIN=/path/to/silo ... (its silo-tools beside it, or TOOLS=; by
#   default both are built here)
# RUNS holds dtDT/rRATE run folders (tools/paper-dt.sh); REF the reference
# logs (default docs/reproduction/resume); options default to --from 100
# --fmax 9 (the reproduction's). DRY=1 lists what it would export.
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."
source tools/cases.sh
RUNS=${RUNS:-/var/tmp/silo-dt}
REF=${REF:-docs/reproduction/resume}
UNTIL=${UNTIL:-200}
ARGS=("$@")
[ ${#ARGS[@]} -gt 0 ] || ARGS=(--from 100 --fmax 9)
command -v xz >/dev/null || { echo "needs xz (apt-get install xz-utils)" >&2; exit 1; }
DATA=docs/accuracy/data
finished() { log_reaches "$1" "$UNTIL"; }
sources=()
for ref in "$REF"/r*-log.csv.xz; do
  [ -f "$ref" ] || continue
  rate=$(basename "$ref" -log.csv.xz)
  sources+=("$ref:dt1e-5-$rate")
done
for log in "$RUNS"/dt*/r*/log.csv; do
  [ -f "$log" ] || continue
  run=$(dirname "$log")
  name="$(basename "$(dirname "$run")")-$(basename "$run")"
  if finished "$log"; then sources+=("$log:$name"); else echo "skipping $log: not at $UNTIL s yet" >&2; fi
done
[ ${#sources[@]} -gt 0 ] || { echo "no logs under $REF or $RUNS" >&2; exit 1; }
if [ -n "${DRY:-}" ]; then
  printf 'would export %s\n' "${sources[@]}"
  exit 0
fi
silo_binaries
mkdir -p "$DATA"
: > "$DATA/wall.txt.new"
files=()
for s in "${sources[@]}"; do
  src=${s%:*} name=${s##*:}
  case $src in *.xz) reader=(xz -dc "$src") ;; *) reader=(cat "$src") ;; esac
  "${reader[@]}" | log_columns t,mean_force,mean_speed,contacts_pp,contacts_wall,max_overlap_d,removed \
    | xz -9 -T1 > "$DATA/$name.csv.xz"
  files+=("$DATA/$name.csv.xz")
  wall="$(dirname "$src")/wall.txt"
  if [ -f "$wall" ]; then
    awk -v n="$name" '{ s += $2 - $1; cpu = ""; for (i = 4; i <= NF; i++) cpu = cpu (i > 4 ? " " : "") $i }
      END { printf "%s %d s (%d starts) on %s\n", n, s, NR, cpu }' "$wall" >> "$DATA/wall.txt.new"
  fi
done
mv "$DATA/wall.txt.new" "$DATA/wall.txt"
printf '%s\n' "${ARGS[@]}" > "$DATA/steps.args"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
plain=()
for f in "${files[@]}"; do
  out="$tmp/$(basename "$f" .xz)"
  xz -dc "$f" > "$out"
  plain+=("$out")
done
[ -z "${WALL:-}" ] || cp "$WALL" "$DATA/wall-projected.txt"
# The figure comes with the table's run: one analysis of the logs, not two.
figure=()
[ ! -f "$DATA/wall-projected.txt" ] || figure=(--wall "$DATA/wall-projected.txt" --plot docs/accuracy/steps.png)
"$TOOLS" steps "${plain[@]}" "${ARGS[@]}" --json > "$DATA/steps.json"
"$TOOLS" steps "${plain[@]}" "${ARGS[@]}" "${figure[@]}" > "$DATA/steps.txt"
sed -i "s|$tmp/||g" "$DATA/steps.json" "$DATA/steps.txt"
echo "wrote $DATA: ${#files[@]} logs, steps.json, steps.txt, wall.txt"
