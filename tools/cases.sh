# shellcheck shell=bash
# Shared by the scripts that run several variants of one bed side by side
# (tools/paper-ensemble.sh, tools/paper-sensitivity.sh); sourced, not run.
#
# silo_binaries: BIN (built here unless given) and TOOLS beside it.
# run_case DIR [PACK ARGS...]: resume DIR/checkpoint.h5 to $UNTIL when there
#   is one; else pack $INPUT into DIR/pack.h5 once (with the extra `silo
#   pack` arguments) and run it at $RATE to $UNTIL; on $THREADS threads;
#   then write DIR/spectra.txt from $FROM on.
# branch_case DIR [SETS...]: resume DIR/checkpoint.h5 to $UNTIL when there
#   is one; else branch $BRANCH (a stored run's checkpoint) into DIR with
#   the `silo run --set` changes SETS and run it to $UNTIL; on $THREADS
#   threads; then write DIR/spectra.txt from $FROM on.
# log_columns COLUMNS: a silo log on stdin with only COLUMNS (comma
#   separated, in that order) and its comment lines, on stdout; a missing
#   column stops it.
# compare_cases OUT LABELS LOGS...: `silo-tools compare` of the logs with
#   those labels (comma separated) over $FROM..$UNTIL, into OUT/compare.txt
#   (also printed) and OUT/compare.json.
# log_reaches LOG T: the log exists and its last row is at T s or later.

silo_binaries() {
  if [ -z "${BIN:-}" ]; then
    ./tools/setup.sh
    cargo build --release --locked --bins
    BIN=$PWD/target/release/silo
  fi
  TOOLS=${TOOLS:-$(dirname "$BIN")/silo-tools}
}

run_case() {
  local dir=$1
  shift
  mkdir -p "$dir"
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN" --threads "$THREADS" run --restart "$dir/checkpoint.h5" -o "$dir" --until "$UNTIL"
  else
    # A stash restores the checkpoint without the pack: no pack needed then.
    [ -f "$dir/pack.h5" ] || "$BIN" --threads "$THREADS" pack "$INPUT" "$@" -o "$dir/pack.h5"
    "$BIN" --threads "$THREADS" run --restart "$dir/pack.h5" --rate "$RATE" --until "$UNTIL" -o "$dir"
  fi
  "$TOOLS" spectra "$dir/log.csv" --from "$FROM" > "$dir/spectra.txt"
}

branch_case() {
  local dir=$1
  shift
  if [ -f "$dir/checkpoint.h5" ]; then
    "$BIN" --threads "$THREADS" run --restart "$dir/checkpoint.h5" -o "$dir" --until "$UNTIL"
  else
    "$BIN" --threads "$THREADS" run --restart "$BRANCH" "$@" -o "$dir" --until "$UNTIL"
  fi
  "$TOOLS" spectra "$dir/log.csv" --from "$FROM" > "$dir/spectra.txt"
}

compare_cases() {
  local out=$1 labels=$2
  shift 2
  "$TOOLS" compare "$@" --labels "$labels" --from "$FROM" --to "$UNTIL" | tee "$out/compare.txt"
  "$TOOLS" compare "$@" --labels "$labels" --from "$FROM" --to "$UNTIL" --json > "$out/compare.json"
}

log_reaches() {
  [ -f "$1" ] && awk -F, -v u="$2" 'END { exit !($1 + 0 >= u - 1e-9) }' "$1"
}

log_columns() {
  awk -F, -v OFS=, -v cols="$1" '
    /^#/ { print; next }
    !have { for (i = 1; i <= NF; i++) col[$i] = i; have = 1
            n = split(cols, want, ",")
            for (j = 1; j <= n; j++) if (!(want[j] in col)) { print "no column " want[j] > "/dev/stderr"; exit 1 } }
    { line = $(col[want[1]]); for (j = 2; j <= n; j++) line = line OFS $(col[want[j]]); print line }
  '
}
