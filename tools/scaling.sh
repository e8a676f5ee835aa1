#!/usr/bin/env bash
# How silo's cost grows with N, on threads and on MPI ranks (issue 15):
# for each bed size, pack (time and memory), then `silo bench` with
# recirculation on 1 and 2 threads and on 2 MPI ranks x 1 thread, with the
# decomposition's ghost share and exchange volume. Prints a markdown table.
#   tools/scaling.sh [DIR=/var/tmp/silo-scaling] [N ...]
# N is one of 15210 (inputs/paper.yaml), 60840, 243360 (inputs/large.yaml),
# 973440; the others are inputs/large.yaml at depth 0.08 m and 1.28 m.
# TILE=1 packs the 243360 and 973440 beds with `silo pack --tile` from the
# 60840 pack (4 and 16 copies through the depth; their random packs take an
# hour or more on 2 cores) instead of from a random cloud; TILE_FROM=243360
# tiles the 973440 bed from the 243360 pack instead (4 copies: 3 seams to
# settle instead of 15).
# PACK_SET="FIELD=VALUE ..." passes `--set` changes to the packs (e.g.
# packing.rest_mean_speed=5e-4: under the paper's e = 0.9 the mean speed of
# the 2.4e5 bed hovers at 1e-4 to 5e-4 m/s and does not reach 1e-4).
# SILO=binary times that build (one with the mpi feature) instead of
# building one. Needs the mpi feature's packages (tools/setup.sh --mpi) and
# GNU time.
# The ranks are timed in both orders of the sums (the canonical one, their
# default, and `--sum-order list`).
# Run it on a quiet machine: it times, and owns every core while it runs.
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."
DIR=${1:-/var/tmp/silo-scaling}
shift || true
if [ $# -gt 0 ]; then sizes=("$@"); else sizes=(15210 60840); fi
command -v /usr/bin/time >/dev/null || { echo "needs GNU time (apt-get install time)" >&2; exit 1; }
mkdir -p "$DIR"
if [ -z "${SILO:-}" ]; then
  cargo build --release --locked --features mpi --bins >/dev/null
  cp "${CARGO_TARGET_DIR:-target}/release/silo" "$DIR/silo-mpi"
  SILO="$DIR/silo-mpi"
fi
STEPS=${STEPS:-400}
REPEATS=${REPEATS:-5}
input_of() {
  case $1 in
    15210) cat inputs/paper.yaml ;;
    60840) sed -e 's/^  depth: 0.32/  depth: 0.08/' -e 's/^  count: 243360/  count: 60840/' inputs/large.yaml ;;
    243360) cat inputs/large.yaml ;;
    973440) sed -e 's/^  depth: 0.32/  depth: 1.28/' -e 's/^  count: 243360/  count: 973440/' inputs/large.yaml ;;
    *) echo "unknown bed size $1 (15210, 60840, 243360 or 973440)" >&2; exit 2 ;;
  esac | sed -e 's/^  rate_per_min: .*/  rate_per_min: 6000/'
}
# `silo bench`'s median for one thread count (its table's second column).
median_of() { awk -v t="$2" '$1 == t && $2 ~ /e/ {print $2}' "$1"; }
echo "| N | pack wall, s | pack max RSS, MB | bench RSS per sphere, B | 1 thread | 2 threads | 2 ranks x 1 thread | ranks / threads | 2 ranks, list order | ranks list / threads | ghosts, % of owned | ghost bytes per step per rank |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for n in "${sizes[@]}"; do
  d="$DIR/n$n"
  mkdir -p "$d"
  input_of "$n" > "$d/input.yaml"
  if [ ! -f "$d/pack.h5" ]; then
    tile=()
    from=60840
    [ "$n" = 973440 ] && from=${TILE_FROM:-60840}
    if [ -n "${TILE:-}" ] && [ "$n" -gt "$from" ]; then
      [ -f "$DIR/n$from/pack.h5" ] || { echo "TILE=1 needs $DIR/n$from/pack.h5: run the $from bed first" >&2; exit 2; }
      tile=(--tile "$DIR/n$from/pack.h5")
      echo "$from" > "$d/pack.tiled"
    fi
    sets=()
    for f in ${PACK_SET:-}; do sets+=(--set "$f"); done
    /usr/bin/time -f "%e %M" -o "$d/pack.time" "$SILO" pack "$d/input.yaml" "${tile[@]}" "${sets[@]}" -o "$d/pack.h5" > "$d/pack.out" 2>&1
  fi
  read -r pack_wall pack_kb < "$d/pack.time"
  [ -f "$d/pack.tiled" ] && pack_wall="$pack_wall (tiled from $(cat "$d/pack.tiled"))"
  /usr/bin/time -f "%M" -o "$d/bench.rss" "$SILO" bench "$d/input.yaml" --bed "$d/pack.h5" \
    --steps "$STEPS" --repeats "$REPEATS" --thread-counts 1,2 > "$d/bench.out" 2>&1
  mpirun --oversubscribe --allow-run-as-root -n 2 "$SILO" --threads 1 bench "$d/input.yaml" --bed "$d/pack.h5" \
    --steps "$STEPS" --repeats "$REPEATS" --thread-counts 1 > "$d/ranks.out" 2>&1
  mpirun --oversubscribe --allow-run-as-root -n 2 "$SILO" --threads 1 bench "$d/input.yaml" --bed "$d/pack.h5" \
    --steps "$STEPS" --repeats "$REPEATS" --thread-counts 1 --sum-order list > "$d/ranks-list.out" 2>&1
  t1=$(median_of "$d/bench.out" 1)
  t2=$(median_of "$d/bench.out" 2)
  r2=$(median_of "$d/ranks.out" 1)
  l2=$(median_of "$d/ranks-list.out" 1)
  ghosts=$(grep -o 'ghosts [0-9.]* % of owned' "$d/ranks.out" | awk '{print $2}')
  bytes=$(grep -o 'ghost motion [0-9]* bytes' "$d/ranks.out" | awk '{print $3}')
  rss=$(awk -v n="$n" '{printf "%.0f", $1 * 1024 / n}' "$d/bench.rss")
  echo "| $n | $pack_wall | $((pack_kb / 1024)) | $rss | $t1 | $t2 | $r2 | $(awk -v a="$r2" -v b="$t2" 'BEGIN {printf "%.2f", a / b}') | $l2 | $(awk -v a="$l2" -v b="$t2" 'BEGIN {printf "%.2f", a / b}') | $ghosts | $bytes |"
done
