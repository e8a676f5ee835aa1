#!/usr/bin/env bash
# The declared analysis of the scaled pebble bed's drains (docs/pebble-bed.md,
# "The declared analysis"), fixed before any stationary drain ran:
#   - the mean velocity profiles v_z(r) at five heights, raw and normalised
#     by each slab's mean, with the solid fraction of each ring, over the
#     window after the first turnover, error bars from 10 batches of frames;
#   - the residence-time distribution from the frames' pass counts;
#   - with WALL=, a wall-friction branch (from the baseline at 40 s) and
#     the baseline, both from WALL_FROM = 80 s (a turnover after the
#     branch point), ring by ring as z on both error bars;
#   - with SLOW=, the half-rate drain: the flow-regime analysis of the
#     quasi-2D paper at the two rates (inputs/pebble-pipeline.yaml);
#   - the runs' logs (the analysis columns), xz-compressed.
# Written into DATA (default docs/pebble-bed/data/drain).
#
#   RUN=/var/tmp/silo-pebble40k/drain tools/pebble-data.sh
#   RUN=... WALL=/path/wall-mu-0.2 SLOW=/path/drain-30000 tools/pebble-data.sh
#   FROM=40, WALL_FROM=80 (s), BIN=/path/to/silo (its silo-tools beside it, or TOOLS=)
#   The regime's window is the pipeline's (80-200 s), whatever FROM says.
#   PIPELINE=inputs/pebble-pipeline.yaml (another only for a smoke test)
#   DRY=1 ...        check the pipeline and print what it would write
set -euo pipefail
export LC_ALL=C
# Run folders given relative to where the script was started.
for v in RUN WALL SLOW; do
  if [ -n "${!v:-}" ]; then
    printf -v "$v" '%s' "$(realpath -m -- "${!v}")"
  fi
done
cd "$(dirname "$0")/.."
source tools/cases.sh
RUN=${RUN:-}
[ -n "$RUN" ] || [ -n "${DRY:-}" ] || { echo "pebble-data.sh: give RUN=the baseline drain folder (frames.h5, log.csv)" >&2; exit 2; }
RUN=${RUN:-RUN}
FROM=${FROM:-40}
WALL_FROM=${WALL_FROM:-80}
DATA=${DATA:-docs/pebble-bed/data/drain}
PIPELINE=${PIPELINE:-inputs/pebble-pipeline.yaml}
# The vessel of inputs/pebble-bed.yaml: radius 1.0 m, the funnel's top at
# 0.29 m; one slab in the funnel, four in the cylinder up to the 2.7 m bed.
HEIGHTS=(0.15 0.5 1.0 1.5 2.0)
CYLINDER=(0.5 1.0 1.5 2.0)
PROFILE=(--radius 1.0 --thickness 0.12 --bins 10 --binning area --batches 10 --diameter 0.06)
COLUMNS=t,mean_force,mean_speed,contacts_pp,contacts_wall,max_overlap_d,removed,mean_vz,moving_down
if [ -n "${DRY:-}" ]; then
  [ -f "$PIPELINE" ] || { echo "pebble-data.sh: $PIPELINE is missing" >&2; exit 1; }
  echo "would write into $DATA: the profiles of $RUN at z = ${HEIGHTS[*]} m from t = $FROM s (${PROFILE[*]}), normalised at ${CYLINDER[*]} m, the residence times${WALL:+, $WALL against it ring by ring from $WALL_FROM s}${SLOW:+, the regime of $RUN and $SLOW by $PIPELINE}"
  exit 0
fi
command -v xz >/dev/null || { echo "needs xz (apt-get install xz-utils)" >&2; exit 1; }
for d in "$RUN" ${WALL:+"$WALL"} ${SLOW:+"$SLOW"}; do
  for f in "$d/frames.h5" "$d/log.csv"; do
    [ -f "$f" ] || { echo "pebble-data.sh: $f is missing" >&2; exit 1; }
  done
done
silo_binaries
mkdir -p "$DATA"
heights() { for z in "$@"; do printf -- '--height\n%s\n' "$z"; done; }
mapfile -t all < <(heights "${HEIGHTS[@]}")
mapfile -t cyl < <(heights "${CYLINDER[@]}")

# profiles NAME FRAMES FROM: raw at every height, normalised in the cylinder.
profiles() {
  local name=$1 frames=$2 from=$3
  "$TOOLS" profile "$frames" "${all[@]}" "${PROFILE[@]}" --from "$from" \
    --csv "$DATA/$name.csv" --plot "$DATA/$name.png" > "$DATA/$name.txt"
  "$TOOLS" profile "$frames" "${cyl[@]}" "${PROFILE[@]}" --from "$from" --normalise \
    --csv "$DATA/$name-normalised.csv" --plot "$DATA/$name-normalised.png" > "$DATA/$name-normalised.txt"
}
profiles profile "$RUN/frames.h5" "$FROM"
"$TOOLS" residence "$RUN/frames.h5" --from "$FROM" \
  --csv "$DATA/rtd.csv" --plot "$DATA/rtd.png" > "$DATA/rtd.txt"
log_columns "$COLUMNS" < "$RUN/log.csv" | xz -9 > "$DATA/drain-log.csv.xz"

if [ -n "${WALL:-}" ]; then
  profiles wall-profile "$WALL/frames.h5" "$WALL_FROM"
  profiles baseline-from-wall "$RUN/frames.h5" "$WALL_FROM"
  log_columns "$COLUMNS" < "$WALL/log.csv" | xz -9 > "$DATA/wall-log.csv.xz"
  # Ring by ring: the branch less the baseline, z on both error bars (the
  # keys are the same writer's numbers; a NaN value or error bar, which
  # some awks read as 0, gives NaN).
  awk -F, 'function bad(x) { return x == "NaN" || x == "nan" }
    NR == FNR { if (FNR > 1) { v[$1 "," $2] = $4; e[$1 "," $2] = $5 }; next }
    FNR == 1 { print "z_m,r_lo_m,r_hi_m,baseline_vz,branch_vz,difference,z"; next }
    { k = $1 "," $2
      if (!(k in v) || bad($4) || bad($5) || bad(v[k]) || bad(e[k])) {
        printf "%s,%s,%s,%s,%s,NaN,NaN\n", $1, $2, $3, (k in v ? v[k] : "NaN"), $4; next }
      d = $4 - v[k]; s = sqrt($5 * $5 + e[k] * e[k])
      printf "%s,%s,%s,%s,%s,%.6e,%s\n", $1, $2, $3, v[k], $4, d, (s > 0 ? sprintf("%.2f", d / s) : "NaN") }' \
    "$DATA/baseline-from-wall.csv" "$DATA/wall-profile.csv" > "$DATA/wall-against-baseline.csv"
fi

if [ -n "${SLOW:-}" ]; then
  log_columns "$COLUMNS" < "$SLOW/log.csv" | xz -9 > "$DATA/slow-log.csv.xz"
  "$TOOLS" compare "$RUN/log.csv" "$SLOW/log.csv" --pipeline "$PIPELINE" > "$DATA/regime.txt"
  "$TOOLS" compare "$RUN/log.csv" "$SLOW/log.csv" --pipeline "$PIPELINE" --json > "$DATA/regime.json"
fi
echo "wrote $DATA"
