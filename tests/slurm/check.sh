#!/usr/bin/env bash
# A real Slurm on this one machine runs an `origami sweep` as a job array; the merged
# results must equal the same sweep run locally (every line, but for timings).
#
#   tests/slurm/check.sh [ORIGAMI_BINARY]     (default: target/debug/origami; needs root)
#
# It installs Debian's slurm-wlm and munge when they are missing, starts munged, slurmctld
# and slurmd from a generated configuration in a temporary folder (unused local ports,
# proctrack/linuxproc, task/none, select/cons_tres), submits tests/slurm/sweep.sbatch as a
# four-task array, waits for it, merges, compares, and stops the daemons it started by their
# PIDs. Nothing outside the temporary folder is configured.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(realpath "${1:-$root/target/debug/origami}")
[ -x "$bin" ] || { echo "check.sh: no $bin: build it first (cargo build -p viewer)" >&2; exit 1; }
patterns="$root/../shared/patterns/origami-simulator/Bases"
[ -d "$patterns" ] || { echo "check.sh: missing $patterns" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "check.sh: run as root (it starts slurmd and munged)" >&2; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null || ! command -v python3 >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge python3 >/dev/null
fi

t=$(mktemp -d /tmp/origami-slurm.XXXXXX)
chmod 0755 "$t"
pids=()
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [ "$rc" != 0 ]; then
    echo "check.sh: failed; the daemons' logs:" >&2
    tail -n 20 "$t"/*.log >&2 2>/dev/null || true
  fi
  rm -rf "$t"
  exit "$rc"
}
trap cleanup EXIT

# Two local TCP ports nobody listens on.
free_port() {
  local p
  for _ in $(seq 200); do
    p=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
  echo "check.sh: no free port" >&2; return 1
}
ctld_port=$(free_port)
d_port=$(free_port)
while [ "$d_port" = "$ctld_port" ]; do d_port=$(free_port); done

host=$(hostname -s 2>/dev/null || uname -n)
mungekey --create --keyfile "$t/munge.key"
chmod 0600 "$t/munge.key"
munged --foreground --force --key-file="$t/munge.key" --socket="$t/munge.sock" \
  --pid-file="$t/munged.pid" --log-file="$t/munged.log" --seed-file="$t/munged.seed" \
  >"$t/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$t/munge.sock" ] && break; sleep 0.1; done

mkdir -p "$t/state" "$t/spool"
cat >"$t/slurm.conf" <<CONF
ClusterName=origami-check
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$t/munge.sock
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/slurmctld.log
SlurmdLogFile=$t/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=check Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$t/slurm.conf"
slurmctld -D -f "$SLURM_CONF" >"$t/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$t/slurmd.out" 2>&1 &
pids+=($!)
for i in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  [ "$i" = 60 ] && { echo "check.sh: the node never came up" >&2; exit 1; }
  sleep 1
done

# The sweep: the app's seven bases × 2 fold percents × 2 stiffnesses = 28 short runs.
mkdir -p "$t/work"
ln -s "$root/../shared/patterns" "$t/work/patterns"
cat >"$t/work/manifest.json" <<JSON
{"inputs": ["patterns/origami-simulator/Bases/*.svg"],
 "grid": {"percent": [50, 100], "fold-stiffness": [0.7, 2]},
 "options": {"steps": 400, "solver": "cpu"},
 "outputs": ["fold"]}
JSON
cd "$t/work"
ORIGAMI="$bin" sbatch --wait --array=0-3 --chdir="$t/work" -o "$t/work/slurm-%A_%a.out" \
  "$root/tests/slurm/sweep.sbatch" manifest.json sharded
"$bin" sweep --merge sharded
"$bin" sweep manifest.json --out local --jobs 2
python3 - <<'PY'
import json
def lines(path):
    out = []
    for l in open(path):
        d = json.loads(l)
        for k in ("seconds", "steps_per_second", "run_seconds", "kernels"):
            d.pop(k, None)
        out.append(d)
    return out
a, b = lines("local/results.jsonl"), lines("sharded/results.jsonl")
assert len(a) == 28, f"{len(a)} local runs, expected 28"
assert a == b, "the Slurm array's merged results differ from the local sweep's"
for k in range(4):
    shard = lines(f"sharded/results-{k}.jsonl")
    assert shard and all(l["index"] % 4 == k for l in shard), f"shard {k}"
for l in a:
    assert l["error"] is None, l
    for o in l["outputs"]:
        assert open("local/" + o, "rb").read() == open("sharded/" + o, "rb").read(), o
print(f"check.sh: a 4-task Slurm array ran {len(b)} runs; merged, they equal the local sweep")
PY
