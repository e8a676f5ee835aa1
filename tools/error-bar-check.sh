#!/usr/bin/env bash
# Are silo-tools' error bars honest? Cuts a log into consecutive windows of
# LEN seconds, analyses each on its own (`silo-tools spectra --json`), and
# sets the scatter of the windows' values (their standard deviation) beside
# the error bar each window quotes (the root mean square of their se). A
# ratio near 1 says the quoted error bar is what another window of that
# length gives; well over 1, that it is too small (a flow with memory longer
# than the window, or one that is not stationary).
#   tools/error-bar-check.sh LOG FROM TO LEN [spectra options...]
#   tools/error-bar-check.sh /var/tmp/silo-paper/r6000/log.csv 30 120 10 --fmax 9
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 4 ] || { sed -n '2,10p' "$0" >&2; exit 2; }
LOG=$1 FROM=$2 TO=$3 LEN=$4
shift 4
TOOLS=${TOOLS:-./target/release/silo-tools}
[ -x "$TOOLS" ] || cargo build --release --locked --bin silo-tools
command -v python3 >/dev/null || { echo "needs python3" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
n=0
start=$FROM
while awk -v s="$start" -v l="$LEN" -v t="$TO" 'BEGIN { exit !(s + l <= t + 1e-9) }'; do
  end=$(awk -v s="$start" -v l="$LEN" 'BEGIN { printf "%.6f", s + l }')
  "$TOOLS" spectra "$LOG" --from "$start" --to "$end" "$@" --json > "$tmp/w$n.json"
  n=$((n + 1))
  start=$end
done
[ "$n" -ge 3 ] || { echo "needs at least 3 windows of $LEN s in $FROM-$TO s, got $n" >&2; exit 1; }
python3 - "$tmp" "$n" "$LOG" "$LEN" <<'PY'
import json, math, sys
tmp, n, log, length = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
ws = [json.load(open(f"{tmp}/w{k}.json")) for k in range(n)]
names = [("rho_df_v", "rho(dF/dt, V)"), ("rho_df_dv", "rho(dF/dt, dV/dt)"),
         ("force_mean", "<F> mean"), ("speed_mean", "<V> mean")]
print(f"# {log}: {n} consecutive windows of {length:g} s")
print("# window (s)     " + "".join(f"{label:>26}" for _, label in names))
for w in ws:
    u = w["uncertainty"]
    cells = "".join(f"{u[k]['value']:>14.4g} +- {u[k]['se']:<8.2g}" for k, _ in names)
    print(f"{w['t_from']:7.2f}-{w['t_to']:7.2f} {cells}")
print("# quantity             mean of windows   sd of windows   rms quoted se   sd / se")
for k, label in names:
    v = [w["uncertainty"][k]["value"] for w in ws]
    se = [w["uncertainty"][k]["se"] for w in ws]
    m = sum(v) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    rms = math.sqrt(sum(s * s for s in se) / n)
    print(f"  {label:<20} {m:>15.4g} {sd:>15.3g} {rms:>15.3g} {sd / rms:>9.2f}")
PY
