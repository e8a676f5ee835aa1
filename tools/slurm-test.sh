#!/usr/bin/env bash
# tools/silo-slurm.sh under a real SLURM: sets up a private single-node
# cluster (slurmctld, slurmd and munged from Debian's packages, started here
# with their own config, ports, key and state in a temporary folder, all
# stopped at the end) and checks, with 1-minute jobs:
#   1. a chain started with `sbatch --time=1 --cpus-per-task=1
#      --signal=B:USR1@45` runs 3 or more jobs (the first stopped by the
#      signal, the others by silo's margin before the limit), each with the
#      first one's limit and CPUs, ends by itself at the target, and its
#      checkpoint datasets, log.csv and frames are bit-identical to one
#      uninterrupted `silo run` to the same --until;
#   2. with SILO_MARGIN=off a job runs into its time limit (SIGTERM, state
#      TIMEOUT), checkpoints and submits the next one; a `scancel` of that
#      one stops the chain: it checkpoints, submits nothing, and no silo is
#      left running.
# Needs root (it installs slurm-wlm, munge and hdf5-tools with apt-get where
# missing and runs the daemons); anywhere else it says SKIPPED and why, and
# SILO_SLURM_TEST=require turns a skip into a failure. It takes about 3 minutes.
#
#   tools/slurm-test.sh                 # the binary: SILO or target/release/silo
#   KEEP=1 tools/slurm-test.sh          # keep the cluster's folder afterwards
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
SILO=$(realpath "${SILO:-target/release/silo}" 2>/dev/null || true)
START=$SECONDS
# Nothing from a SLURM this runs under (or an sbatch default) reaches the
# private cluster's jobs.
for v in $(compgen -e | grep -E '^(SLURM|SBATCH|SALLOC|SRUN|SQUEUE)_' || true); do unset "$v"; done
unset SILO_MARGIN

say() { echo "slurm-test: $*" >&2; }
skip() {
  say "=================================================================="
  say "SKIPPED: the real-SLURM test of tools/silo-slurm.sh did not run:"
  say "  $*"
  say "=================================================================="
  failed=0
  [ "${SILO_SLURM_TEST:-}" != require ] || exit 1
  exit 0
}

[ -x "$SILO" ] || { say "no silo binary (${SILO:-target/release/silo}): cargo build --release first"; exit 1; }

T=$(mktemp -d /tmp/silo-slurm-test.XXXXXX)
chmod 755 "$T"
export SLURM_CONF=$T/slurm.conf SILO
pids=()
failed=1
cleanup() {
  set +e
  if [ -f "$T/slurm.conf" ] && [ -f "$T/slurmctld.pid" ]; then
    ids=$(squeue -h -o %i 2>/dev/null)
    if [ -n "$ids" ]; then
      # shellcheck disable=SC2086 # one id a word
      scancel $ids
      for _ in $(seq 45); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 1; done
    fi
  fi
  for f in slurmd slurmctld; do
    [ -f "$T/$f.pid" ] && kill "$(cat "$T/$f.pid")" 2>/dev/null
  done
  [ -S "$T/munge/sock" ] && munged --stop --socket="$T/munge/sock" >/dev/null 2>&1
  for p in "${pids[@]}" $(pgrep -f -- "-o $T/"); do kill "$p" 2>/dev/null; done
  sleep 1
  if [ "$failed" = 1 ]; then
    say "FAILED after $((SECONDS - START)) s; logs:"
    for f in "$T"/silo-*.log "$T"/slurmctld.log "$T"/slurmd.log; do
      [ -f "$f" ] && { echo "== $f"; tail -n 40 "$f"; } >&2
    done
  fi
  if [ "$failed" = 1 ] || [ -n "${KEEP:-}" ]; then say "kept $T"; else rm -rf "$T"; fi
}
trap cleanup EXIT
fail() { say "FAIL: $*"; exit 1; }

cd "$T"
"$SILO" pack "$ROOT/inputs/demo.yaml" -o bed.h5 >pack.log 2>&1 || fail "silo pack: $(cat pack.log)"

# 0. No SLURM needed: signals in quick succession (SLURM's USR1 then its
# SIGTERM, a scancel on top) must not make the script exit before silo has.
"$ROOT/tools/silo-slurm.sh" "$T/bed.h5" "$T/signals" 6000 100 >signals.log 2>&1 &
p=$!
sleep 3
kill -USR1 "$p"
kill -TERM "$p"
kill -HUP "$p"
wait "$p" || fail "silo-slurm.sh exited $? on three signals: $(cat signals.log)"
left=$(pgrep -f -- "-o $T/signals" || true)
[ -z "$left" ] || fail "silo-slurm.sh exited with silo still running"
grep -q "^stopped at t = " signals.log || fail "no checkpoint after three signals: $(cat signals.log)"
say "three signals at once: the script waited for silo's checkpoint"

[ "$(id -u)" -eq 0 ] || skip "it needs root to install and run slurmctld/slurmd (uid $(id -u))"
need=()
for c in slurmctld:slurmctld slurmd:slurmd sbatch:slurm-client munged:munge h5dump:hdf5-tools; do
  command -v "${c%%:*}" >/dev/null || need+=("${c#*:}")
done
if [ ${#need[@]} -gt 0 ]; then
  command -v apt-get >/dev/null || skip "no apt-get to install ${need[*]}"
  say "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null; } ||
    skip "apt-get could not install ${need[*]}"
fi

# A port nothing listens on, from 16800 up.
free_port() {
  local p=$1
  while (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; do p=$((p + 1)); done
  echo "$p"
}

# munged with its own key and socket: the machine's munge, if any, is left alone.
mkdir -m 700 "$T/munge"
head -c 1024 /dev/urandom >"$T/munge/munge.key"
chmod 400 "$T/munge/munge.key"
munged --force --socket="$T/munge/sock" --key-file="$T/munge/munge.key" \
  --log-file="$T/munge/log" --pid-file="$T/munge/pid" --seed-file="$T/munge/seed"
chmod 711 "$T/munge"

mkdir "$T/state" "$T/spool"
node=$(slurmd -C | head -n 1)
name=$(sed -n 's/^NodeName=\([^ ]*\).*/\1/p' <<<"$node")
ctld_port=$(free_port 16817)
d_port=$(free_port $((ctld_port + 1)))
cat >"$SLURM_CONF" <<EOF
ClusterName=silotest
SlurmctldHost=$name(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge/sock
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
KillWait=30
MinJobAge=3600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=$name Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 30); do
  [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break
  sleep 1
done
[ "$(sinfo -h -o %T 2>/dev/null)" = idle ] || fail "the node did not come up idle: $(sinfo 2>&1)"
say "SLURM $(sinfo -V | awk '{print $2}') up on $name ($(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node") CPUs), config $SLURM_CONF"

# The target: 2.2 jobs' worth of work at this machine's full speed, so the
# chain needs 3 or more 1-minute jobs: silo runs 44 s of each (60 s less a
# 15 s margin), and 30 s at most of the first one (its USR1 comes at
# SLURM's first look after the start). Beside the reference run and part 3
# on 2 cores the jobs run slower, and the chain is longer.
c0=$(date +%s.%N)
"$SILO" --threads 1 run --restart bed.h5 -o calibrate --rate 6000 --until 0.1 >/dev/null
c1=$(date +%s.%N)
UNTIL=$(awk -v a="$c0" -v b="$c1" 'BEGIN {printf "%.2f", 2.2 * 44 * 0.1 / (b - a)}')
say "target --until $UNTIL s (0.1 s took $(awk -v a="$c0" -v b="$c1" 'BEGIN {printf "%.1f", b - a}') s)"

job_field() { scontrol show job -o "$1" | tr ' ' '\n' | sed -n "s|^$2=||p"; }
chain_of() { # the chain from its first job: one id a line, following "submitted job N"
  local id=$1
  while [ -n "$id" ]; do
    echo "$id"
    id=$(sed -n 's/.*submitted job \([0-9]*\).*/\1/p' "silo-$id.log" 2>/dev/null | tail -n 1 || true)
  done
}
wait_gone() { # name, seconds: until no job of that name is pending or running
  for _ in $(seq "$2"); do
    [ -z "$(squeue -h -n "$1" -o %i)" ] && return 0
    sleep 1
  done
  fail "jobs named $1 still queued after $2 s: $(squeue -n "$1" 2>&1)"
}

# 1. The chain, with the uninterrupted reference beside it.
first=$(sbatch --parsable --job-name=chain --time=1 --cpus-per-task=1 --signal=B:USR1@45 \
  "$ROOT/tools/silo-slurm.sh" "$T/bed.h5" "$T/chain" 6000 "$UNTIL")
"$SILO" --threads 1 run --restart bed.h5 -o ref --rate 6000 --until "$UNTIL" >ref.log 2>&1 &
pids+=($!)
# 2. Into the time limit, then scancel.
a=$(SILO_MARGIN=off sbatch --parsable --job-name=cancel --time=1 --cpus-per-task=1 \
  "$ROOT/tools/silo-slurm.sh" "$T/bed.h5" "$T/cancel" 6000 100)
say "chain: job $first; time limit then scancel: job $a"

# 2 first: it ends sooner. Job A runs into its limit (SLURM enforces it up to
# 30 s late) and submits B; B is cancelled 10 s after it starts.
for _ in $(seq 200); do
  b=$(sed -n 's/.*submitted job \([0-9]*\).*/\1/p' "silo-$a.log" 2>/dev/null || true)
  [ -n "$b" ] && [ "$(job_field "$b" JobState)" = RUNNING ] && break
  sleep 1
done
[ -n "$b" ] || fail "job $a submitted no next job"
sleep 10
scancel "$b"
wait_gone cancel 60
[ "$(job_field "$a" JobState)" = TIMEOUT ] || fail "job $a: $(job_field "$a" JobState), not TIMEOUT"
grep -q "DUE TO TIME LIMIT" "silo-$a.log" || fail "job $a did not reach its time limit"
[ "$(job_field "$b" JobState)" = CANCELLED ] || fail "job $b: $(job_field "$b" JobState), not CANCELLED"
grep -q "not resubmitting" "silo-$b.log" || fail "job $b did not stop the chain"
! grep -q "submitted job" "silo-$b.log" || fail "job $b submitted a job after scancel"
ta=$(sed -n 's/^reached t = \([^ ]*\) s.*/\1/p' "silo-$a.log")
tb=$(sed -n 's/^stopped at t = \([^ ]*\) s.*/\1/p' "silo-$b.log")
awk -v a="$ta" -v b="$tb" 'BEGIN {exit !(a > 0 && b > a)}' || fail "checkpoint times $ta (job $a), $tb (job $b)"
[ "$(job_field "$b" TimeLimit)" = 00:01:00 ] || fail "job $b: limit $(job_field "$b" TimeLimit)"
say "time limit: job $a TIMEOUT after $(job_field "$a" RunTime) at t = $ta s, submitted $b; scancel: job $b CANCELLED at t = $tb s, nothing submitted"

wait_gone chain 600
mapfile -t chain < <(chain_of "$first")
say "chain: ${#chain[@]} jobs (${chain[*]})"
[ "${#chain[@]}" -ge 3 ] || fail "a chain of ${#chain[@]} jobs, not 3 or more"
for j in "${chain[@]}"; do
  s=$(job_field "$j" JobState)
  l=$(job_field "$j" TimeLimit)
  c=$(job_field "$j" CPUs/Task)
  e=$(job_field "$j" ExitCode)
  r=$(job_field "$j" RunTime)
  say "  job $j: $s after $r, exit $e, limit $l, $c CPU(s): $(grep -E '^(got|reached|done)' "silo-$j.log" | tr '\n' ' ' || true)"
  if [ "$s" != COMPLETED ] || [ "$e" != 0:0 ]; then fail "job $j ended $s with $e"; fi
  if [ "$l" != 00:01:00 ] || [ "$c" != 1 ]; then fail "job $j: limit $l, $c CPU(s), not the first job's"; fi
done
grep -q "got USR1" "silo-$first.log" || fail "job $first did not stop on its USR1"
last=${chain[-1]}
grep -q "^done: t = " "silo-$last.log" || fail "the chain's last job $last is not done"

wait "${pids[0]}" || fail "the reference run failed: $(cat ref.log)"
pids=()
"$SILO" info chain/checkpoint.h5 | grep -E '^ +time' >&2
same() { cmp -s <(h5dump -d "$2" -m %.17g "$1/$3" | tail -n +2) <(h5dump -d "$2" -m %.17g "ref/$3" | tail -n +2); }
n=0
for f in checkpoint.h5 frames.h5; do
  for d in $(h5ls -r "ref/$f" | awk '$2 == "Dataset" {print $1}'); do
    same chain "$d" "$f" || fail "chain/$f $d differs from the uninterrupted run"
    n=$((n + 1))
  done
done
cmp -s chain/log.csv ref/log.csv || fail "chain/log.csv differs from the uninterrupted run"
say "bit-identical to one uninterrupted run: $n datasets of checkpoint.h5 and frames.h5, log.csv ($(grep -vc '^#' ref/log.csv) lines)"

left=$(pgrep -f -- "-o $T/" || true)
[ -z "$left" ] || fail "silo still running: $(ps -o pid,args -p "$left")"
failed=0
say "PASSED in $((SECONDS - START)) s"
