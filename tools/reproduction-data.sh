#!/usr/bin/env bash
# Export what the reproduction needs from the run folders into
# docs/reproduction/data, so that anyone can re-check the summary:
#   - per rate, the log columns t, mean_force (with its particle and wall
#     parts) and mean_speed at the full 1 ms, xz-compressed (rNNN.csv.xz);
#   - summary.args, the silo-tools compare options, and summary.json, what
#     they give; tests/reproduction.rs recomputes it from the logs;
#   - against-paper.txt: the paper's values (inputs/paper-reference.yaml)
#     beside silo's, each with its verdict against silo's error bar;
#   - timebase.txt: the correlations with the derivative taken over 2, 10,
#     20, 100 and 200 ms of point samples, and over 10 ms to 0.4 s of block
#     means (the paper states neither its sampling interval nor whether its
#     series are samples or averages);
#   - levels.txt: <F> and <V> of every rate in bins of 250 spheres
#     discharged, to 2000 (silo-tools levels);
#   - the figures under docs/reproduction: fig2.png (all rates),
#     fig2-discharged.png (against the spheres discharged), and per rate
#     rNNN-fig4/5/6.png.
#   tools/reproduction-data.sh [RUNS=/var/tmp/silo-paper] [compare options...]
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."
source tools/cases.sh
RUNS=${1:-/var/tmp/silo-paper}
shift || true
ARGS=("$@")
[ ${#ARGS[@]} -gt 0 ] || ARGS=(--from 100)
command -v xz >/dev/null || { echo "needs xz (apt-get install xz-utils)" >&2; exit 1; }
cargo build --release --locked --bins
DATA=docs/reproduction/data
mkdir -p "$DATA"
logs=()
for dir in "$RUNS"/r*/; do
  [ -f "$dir/log.csv" ] || continue
  name=$(basename "$dir")
  log_columns t,mean_force,mean_force_pp,mean_force_wall,mean_speed < "$dir/log.csv" | xz -9 -T1 > "$DATA/$name.csv.xz"
  logs+=("$DATA/$name.csv.xz")
done
[ ${#logs[@]} -gt 0 ] || { echo "no run folders with a log.csv under $RUNS" >&2; exit 1; }
printf '%s\n' "${ARGS[@]}" > "$DATA/summary.args"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
plain=()
for f in "${logs[@]}"; do
  out="$tmp/$(basename "$f" .xz)"
  xz -dc "$f" > "$out"
  plain+=("$out")
done
./target/release/silo-tools compare "${plain[@]}" "${ARGS[@]}" --json > "$DATA/summary.json"
./target/release/silo-tools compare "${plain[@]}" "${ARGS[@]}" > "$DATA/summary.txt"
./target/release/silo-tools compare "${plain[@]}" "${ARGS[@]}" --reference inputs/paper-reference.yaml \
  | sed -n '/^against /,$p' > "$DATA/against-paper.txt"
sed -i "s|$tmp/||g" "$DATA/summary.json" "$DATA/summary.txt" "$DATA/against-paper.txt"
FIGS=docs/reproduction
./target/release/silo-tools compare "${plain[@]}" "${ARGS[@]}" --plots "$FIGS" 2>/dev/null
# The rates at equal numbers of spheres discharged (the fill's memory goes
# as spheres leave): the table in bins of 250 to 2000 (all that 600/min
# reaches by 200 s) and Fig. 2 against the count.
./target/release/silo-tools levels "${plain[@]}" --upto 2000 --plot "$FIGS/fig2-discharged.png" 2>/dev/null \
  | sed "s|$tmp/||g" > "$DATA/levels.txt"
{
  echo "# rho(dF/dt, V) and rho(dF/dt, dV/dt) +- error bar against the derivative's interval (2 x step), point samples (--resample STEP) or block means (--average STEP)"
  echo "# compare options: ${ARGS[*]}"
  # point: samples every STEP (--resample); mean: means over blocks of STEP
  # (--average), what a code writing averaged output would give.
  for f in "${plain[@]}"; do
    for how in point:--resample mean:--average; do
      steps="0.001 0.005 0.01 0.05 0.1"
      [ "$how" = mean:--average ] && steps="0.005 0.01 0.05 0.1 0.15 0.2"
      for step in $steps; do
        { ./target/release/silo-tools spectra "$f" "${ARGS[@]}" "${how#*:}" "$step" 2>/dev/null || echo "rho(dF/dt, V) n/a (window too short) rho(dF/dt, dV/dt) n/a"; } \
          | awk -v n="$(basename "$f" .csv)" -v s="$step" -v h="${how%%:*}" '
              $1 == "rho(dF/dt," && $2 == "V)" && $3 == "n/a" {v = "n/a"; w = "n/a (window too short at this step)"}
              $1 == "rho(dF/dt," && $2 == "V)" && $3 != "n/a" {v = $3 " " $4 " " $5}
              $1 == "rho(dF/dt," && $2 == "dV/dt)" {w = $3 " " $4 " " $5}
              END {printf "%-8s %-5s d/dt over %6.3f s   rho(dF/dt,V) %-18s rho(dF/dt,dV/dt) %s\n", n, h, 2 * s, v, w}'
      done
    done
  done
} > "$DATA/timebase.txt"
for f in "${plain[@]}"; do
  name=$(basename "$f" .csv)
  rm -rf "$tmp/plots"
  ./target/release/silo-tools spectra "$f" "${ARGS[@]}" --plots "$tmp/plots" > /dev/null 2>&1
  for fig in fig4 fig5 fig6; do cp "$tmp/plots/$fig.png" "$FIGS/$name-$fig.png"; done
done
# The declared pipeline's verdicts and the sensitivity map, from the logs
# just exported.
tools/pipeline-data.sh
ls -l "$DATA" "$FIGS"
