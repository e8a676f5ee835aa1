#!/usr/bin/env bash
# LIGGGHTS 3.8 and silo side by side on the same settled paper bed: same
# contact law (Hooke with tangential history, k_n = 1e4 N/m, e = 0.9 on the
# effective mass, mu = 0.3), dt = 1e-5 s, skin 0.003 m, closed outlet.
# LIGGGHTS fills and settles the bed (tools/liggghts/in.fill, about 2.5 min);
# `silo import` takes the same positions into inputs/paper-channel.yaml.
# Both are then timed on 1 and 2 cores, in the same run, and the ratio printed.
#   tools/liggghts-compare.sh            (WORK=runs/liggghts CLEAN=3 by default)
# DRY=1 checks the set-up (the LIGGGHTS inputs, python3, whether LIGGGHTS
# is installed) and prints what it would run, without installing or timing.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
WORK=${WORK:-runs/liggghts}
CLEAN=${CLEAN:-3}
if [ -n "${DRY:-}" ]; then
  for f in in.fill in.materials_walls in.production gen_hopper_stl.py run_timing.sh summarize_timing.py; do
    [ -f "tools/liggghts/$f" ] || { echo "liggghts-compare.sh: tools/liggghts/$f is missing" >&2; exit 1; }
  done
  command -v python3 >/dev/null || { echo "liggghts-compare.sh: needs python3" >&2; exit 1; }
  if command -v liggghts >/dev/null; then
    echo "LIGGGHTS: $(command -v liggghts)"
  else
    echo "LIGGGHTS: not installed; would install liggghts openmpi-bin (as root)"
  fi
  echo "would fill and settle the bed in $WORK (unless $WORK/out/settled.dump exists), import it with silo, and time both on 1 and 2 cores (CLEAN=$CLEAN)"
  exit 0
fi
./tools/setup.sh
if ! command -v liggghts >/dev/null; then
  if [ "$(id -u)" -eq 0 ]; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts openmpi-bin >/dev/null
  else
    echo "needs LIGGGHTS: sudo apt-get install -y liggghts openmpi-bin" >&2; exit 1
  fi
fi
cargo build --release --locked --bins
SILO=$ROOT/target/release/silo
mkdir -p "$WORK/out"
# The inputs and helpers, with the large bed's folder (tools/liggghts-large.sh).
cp -R tools/liggghts/. "$WORK/"
cd "$WORK"
python3 gen_hopper_stl.py
if [ ! -f out/settled.dump ]; then
  echo "LIGGGHTS: filling and settling the bed (in.fill)" >&2
  liggghts -in in.fill -log out/log.fill > out/fill.stdout
fi
"$SILO" import "$ROOT/inputs/paper-channel.yaml" out/settled.dump -o out/bed.h5
rm -f out/timing/summary.tsv
echo "LIGGGHTS: timing on 1 and 2 MPI ranks" >&2
SKIN=0.003 CLEAN=$CLEAN NSTEPS1=8000 NSTEPS2=16000 ./run_timing.sh > out/liggghts-timing.txt
python3 summarize_timing.py out/timing/summary.tsv | tee out/liggghts-summary.txt
echo "silo: timing on 1 and 2 threads" >&2
"$SILO" bench "$ROOT/inputs/paper-channel.yaml" --bed out/bed.h5 --rate 0 --steps 2000 --repeats 5 | tee out/silo-bench.txt
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
lig() { awk -F'\t' -v np="$1" 'NR>1 && $1==np && $17==1 {print $7}' out/timing/summary.tsv | median; }
sil() { awk -v t="$1" '$1==t && $2 ~ /^[0-9.]+e[+-]?[0-9]+$/ {print $2}' out/silo-bench.txt; }
l1=$(lig 1); l2=$(lig 2); s1=$(sil 1); s2=$(sil 2)
echo
printf "%-22s %14s %14s %10s\n" "particle-steps/s" "1 core" "2 cores" "scaling"
awk -v a="$l1" -v b="$l2" 'BEGIN {printf "%-22s %14.4g %14.4g %9.2fx\n", "LIGGGHTS 3.8 (MPI)", a, b, b/a}'
awk -v a="$s1" -v b="$s2" 'BEGIN {printf "%-22s %14.4g %14.4g %9.2fx\n", "silo (threads)", a, b, b/a}'
awk -v a="$s1" -v b="$s2" -v c="$l1" -v d="$l2" 'BEGIN {printf "%-22s %13.2fx %13.2fx\n", "silo / LIGGGHTS", a/c, b/d}'
