#!/usr/bin/env bash
# LIGGGHTS 3.8 and silo side by side on silo's settled bed of inputs/large.yaml
# (243360 spheres, 1.6 m wide, 0.32 m deep, slot 0.24 m closed flush at z = 0):
# the same contact law and step as tools/liggghts-compare.sh (in.materials_walls),
# but the bed is silo's pack, carried to LIGGGHTS as a data file
# (tools/liggghts/large/silo_to_data.py; the tangential springs are not carried:
# LIGGGHTS starts every contact without shear history, so its bed first creeps
# a little, KE ~0.1 J falling to ~0.01 J over the first 1000 steps, no neighbour
# rebuild). Both are timed on 1 and 2 cores (LIGGGHTS: MPI ranks, the bed split
# along y; silo: threads) and the ratio printed. Nothing is built: give the silo
# binary. Run it on a quiet machine.
#   SILO=/path/to/silo tools/liggghts-large.sh
#   [WORK=/var/tmp/lig-large] [PACK=/var/tmp/silo-scaling/n243360/pack.h5]
#   [NSTEPS1=500] [NSTEPS2=1000] [CLEAN=3] [NPLIST="1 2"] [SILO_STEPS=1000] [SILO_REPEATS=3] [SILO_WARMUP=200]
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
WORK=${WORK:-/var/tmp/lig-large}
PACK=${PACK:-/var/tmp/silo-scaling/n243360/pack.h5}
SILO=${SILO:-$ROOT/target/release/silo}
YAML=${YAML:-$ROOT/inputs/large.yaml}
NSTEPS1=${NSTEPS1:-500}; NSTEPS2=${NSTEPS2:-1000}; CLEAN=${CLEAN:-3}; NPLIST=${NPLIST:-"1 2"}
SILO_STEPS=${SILO_STEPS:-1000}; SILO_REPEATS=${SILO_REPEATS:-3}
PY=${PY:-/usr/bin/python3}
for c in liggghts mpirun "$SILO" "$PY"; do
  command -v "$c" >/dev/null || { echo "needs $c (LIGGGHTS: apt-get install liggghts openmpi-bin; silo: SILO=...)" >&2; exit 1; }
done
[ -f "$PACK" ] || { echo "no pack $PACK (silo pack $YAML -o ...)" >&2; exit 1; }
PACK=$(readlink -f "$PACK"); SILO=$(readlink -f "$(command -v "$SILO")"); YAML=$(readlink -f "$YAML")
mkdir -p "$WORK/out"
cp tools/liggghts/{in.production,in.materials_walls,gen_hopper_stl.py,run_timing.sh,summarize_timing.py} \
   tools/liggghts/large/{in.production_large,in.check_large,silo_to_data.py} "$WORK/"
cd "$WORK"
# the walls in.production_large assumes, checked against the pack's own input
"$PY" silo_to_data.py "$PACK" large.data \
  --expect "depth=0.32 width=1.6 angle=30 orifice=0.24 channel=0 diameter=0.012 density=2500" | tee out/convert.txt
"$PY" gen_hopper_stl.py hopper_large.stl --depth 0.32 --width 1.6 --orifice 0.24 --angle 30 --channel 0
rm -f out/timing/summary.tsv
echo "LIGGGHTS: timing on 1 and 2 MPI ranks ($NSTEPS1 / $NSTEPS2 steps)" >&2
INPUT=in.production_large SKIN=0.003 CLEAN=$CLEAN NSTEPS1=$NSTEPS1 NSTEPS2=$NSTEPS2 NPLIST="$NPLIST" \
  ./run_timing.sh > out/liggghts-timing.txt
"$PY" summarize_timing.py out/timing/summary.tsv | tee out/liggghts-summary.txt
for f in out/timing/np*.log; do awk -v f="$f" '/^ +Step/{getline a; getline b; print f": "a" -> "b}' "$f"; done \
  | sed 's/  */ /g' > out/liggghts-thermo.txt   # step atoms ke rke zmax cnave cpu, first -> last step
echo "silo: timing on 1 and 2 threads ($SILO_STEPS steps x $SILO_REPEATS)" >&2
"$SILO" bench "$YAML" --bed "$PACK" --rate 0 --steps "$SILO_STEPS" --repeats "$SILO_REPEATS" \
  --warmup "${SILO_WARMUP:-200}" --thread-counts 1,2 | tee out/silo-bench.txt
median() { sort -g | awk '{a[NR]=$1} END {if (NR) print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
lig() {  # the clean runs' median, or all runs' if none was clean
  local m; m=$(awk -F'\t' -v np="$1" 'NR>1 && $1==np && $17==1 {print $7}' out/timing/summary.tsv | median)
  [ -n "$m" ] || { echo "warning: no clean LIGGGHTS run on $1 rank(s), median of all" >&2
                   m=$(awk -F'\t' -v np="$1" 'NR>1 && $1==np {print $7}' out/timing/summary.tsv | median); }
  echo "$m"
}
sil() { awk -v t="$1" '$1==t && $2 ~ /^[0-9.]+e[+-]?[0-9]+$/ {print $2}' out/silo-bench.txt; }
l1=$(lig 1); l2=$(lig 2); s1=$(sil 1); s2=$(sil 2)
{
echo
echo "243360 spheres (inputs/large.yaml, silo's pack), dt = 1e-5 s, skin 0.003 m, closed bed"
printf "%-22s %14s %14s %10s\n" "particle-steps/s" "1 core" "2 cores" "scaling"
r() { awk -v a="$1" -v b="$2" 'BEGIN {if (a > 0 && b > 0) printf "%.2fx", b/a; else printf "-"}'; }
printf "%-22s %14.4g %14.4g %10s\n" "LIGGGHTS 3.8 (MPI)" "${l1:-0}" "${l2:-0}" "$(r "$l1" "$l2")"
printf "%-22s %14.4g %14.4g %10s\n" "silo (threads)" "${s1:-0}" "${s2:-0}" "$(r "$s1" "$s2")"
printf "%-22s %14s %14s\n" "silo / LIGGGHTS" "$(r "$l1" "$s1")" "$(r "$l2" "$s2")"
} | tee out/comparison.txt
