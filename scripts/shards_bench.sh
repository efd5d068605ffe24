#!/usr/bin/env bash
# The skin in shard processes beside one process, side by side in one run (docs/BENCHMARKS.md,
# "Shards"). Usage: scripts/shards_bench.sh [CELLS] [DURATION_S]; prints one JSON line per run.
set -euo pipefail
cells=${1:-30000}
dur=${2:-0.2}
here=$(cd "$(dirname "$0")/.." && pwd)
hx=${HEXSKIN:-$here/target/release/hexskin}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
port=7490
summary() { # label file
  python3 - "$1" "$2" <<'PY'
import json, sys
r = json.load(open(sys.argv[2]))
keep = ["delivered", "sim_time_s", "wall_time_s", "real_time_factor", "cpu_time_s", "events_processed"]
out = {"run": sys.argv[1], **{k: r.get(k) for k in keep}}
if "shards" in r:
    out["bytes_up"] = r["shards"]["bytes_up"]
    out["windows_sent"] = r["shards"]["windows_sent"]
print(json.dumps(out))
PY
}
for t in 1 2; do
  "$hx" topology --cells "$cells" --duration "$dur" --json --timing --threads "$t" > "$tmp/t$t.json"
  summary "one process, $t thread(s)" "$tmp/t$t.json"
done
for n in 2 3; do
  port=$((port + 1))
  "$hx" topology --cells "$cells" --duration "$dur" --json --timing --shards "$n" \
    --listen "tcp/127.0.0.1:$port" > "$tmp/s$n.json" &
  coord=$!
  for k in $(seq 1 "$n"); do
    "$hx" shard --cells "$cells" --shard "$k/$n" --connect "tcp/127.0.0.1:$port" --json \
      > "$tmp/s$n-$k.json" &
  done
  wait
  summary "$n shards" "$tmp/s$n.json"
  python3 - "$tmp/t1.json" "$tmp/s$n.json" <<'PY'
import json, sys
skip = {"wall_time_s", "real_time_factor", "cpu_time_s", "real_time_factor_cpu", "events_per_s", "shards"}
a, b = (json.load(open(f)) for f in sys.argv[1:])
same = {k: v for k, v in a.items() if k not in skip} == {k: v for k, v in b.items() if k not in skip}
print(json.dumps({"report_identical_to_one_process": same}))
PY
done
