#!/usr/bin/env bash
# A real Slurm job array on this machine, not a simulation of one: installs Debian's
# slurm-wlm and munge, starts a single-node cluster (munged, slurmctld, slurmd), submits the
# suite of every shipped world × seeds 1–4 as a 4-task `sbatch --array` with a merge job
# that depends on it (afterok), waits, and checks that the merged JUnit report has every
# case exactly once and that every verdict equals that of one unsharded local run.
# Needs root (apt-get, the daemons). The daemons it started are stopped at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
started=$(date +%s)

if [ "$(id -u)" != 0 ]; then
  echo "slurm-smoke: needs root (installs packages and starts the Slurm daemons)" >&2
  exit 2
fi
BIN=$ROOT/target/release/trussclimb
[ -x "$BIN" ] || cargo build --release --locked

if ! command -v sbatch >/dev/null || ! command -v munged >/dev/null \
  || ! command -v jq >/dev/null || ! command -v xmllint >/dev/null; then
  echo "== installing slurm-wlm, munge, jq, libxml2-utils"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge jq libxml2-utils >/dev/null
fi

WORK=$(mktemp -d /tmp/trussclimb-slurm.XXXXXX)
chmod 755 "$WORK"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do
    [ -f "$p" ] && kill "$(cat "$p")" 2>/dev/null || true
  done
}
trap cleanup EXIT

echo "== munge"
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  mkdir -p /run/munge /var/log/munge /var/lib/munge /etc/munge
  [ -f /etc/munge/munge.key ] || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
  chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
  chmod 400 /etc/munge/munge.key
  munged --force
  PIDS+=(/run/munge/munged.pid)
  munge -n | unmunge >/dev/null
fi

echo "== slurmctld and slurmd (one node, configuration in $WORK)"
HOST=$(hostname -s)
NODE=$(slurmd -C | head -n 1)
export SLURM_CONF=$WORK/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=local
SlurmctldHost=$HOST
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
SlurmUser=root
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmdSpoolDir=$WORK/slurmd
StateSaveLocation=$WORK/state
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
$NODE State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
mkdir -p "$WORK/slurmd" "$WORK/state" "$WORK/out"
slurmctld
PIDS+=("$WORK/slurmctld.pid")
slurmd
PIDS+=("$WORK/slurmd.pid")
for _ in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^idle' && break
  sleep 1
done
sinfo

WORLDS="paper-5d paper-6d climb-5d climb-6d"
SUITE="verify $WORLDS --seeds 1..4"

echo "== sbatch --array=0-3, then the merge job (afterok)"
cat >"$WORK/shard.sh" <<EOF
#!/usr/bin/env bash
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=$WORK/out/shard-%a.log
exec "$BIN" $SUITE -j 1 --jsonl "$WORK/out/shard-\$SLURM_ARRAY_TASK_ID.jsonl"
EOF
cat >"$WORK/merge.sh" <<EOF
#!/usr/bin/env bash
#SBATCH --output=$WORK/out/merge.log
"$BIN" report merge $WORK/out/shard-*.jsonl --junit "$WORK/out/all.xml" --json >"$WORK/out/merged.json"
echo \$? >"$WORK/out/merge.rc"
EOF
array=$(sbatch --parsable "$WORK/shard.sh")
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes "$WORK/merge.sh")
echo "array job $array, merge job $merge"
# A long-enough wait: the suite takes minutes on two cores.
for _ in $(seq 1800); do
  [ -z "$(squeue -h -j "$array,$merge" 2>/dev/null)" ] && break
  sleep 1
done
cat "$WORK"/out/shard-*.log | grep -E '^shard ' || true
if [ ! -f "$WORK/out/merge.rc" ]; then
  echo "slurm-smoke: the merge job did not run (a shard failed?); logs in $WORK/out" >&2
  exit 1
fi
echo "merge exit code $(cat "$WORK/out/merge.rc")"

echo "== the same suite unsharded, locally"
"$BIN" $SUITE --jsonl "$WORK/local.jsonl" >/dev/null
"$BIN" report merge "$WORK/local.jsonl" --json >"$WORK/local.json"

echo "== checks"
xmllint --noout --schema tests/data/junit-10.xsd "$WORK/out/all.xml"
total=$(jq '.cases | length' "$WORK/local.json")
names=$(xmllint --xpath '//testcase/@name' "$WORK/out/all.xml" | tr ' ' '\n' | grep -c 'name=')
unique=$(xmllint --xpath '//testcase/@name' "$WORK/out/all.xml" | tr ' ' '\n' | grep 'name=' | sort -u | wc -l)
echo "local cases $total, merged JUnit testcases $names ($unique distinct)"
[ "$names" = "$total" ] && [ "$unique" = "$total" ]
# Verdicts without wall-clock fields: id, exit code, reasons, failures, every step's pass,
# contacts, cross-check and clearance, every switch's pass.
verdicts='[.cases[] | {id, exit_code, reasons, failures,
  steps: [.steps[]? | {step, pass, contacts, cross_check, clearance, tracking}],
  switches: [.switches[]? | {pass, max_link_jump_m}]}]'
diff <(jq -S "$verdicts" "$WORK/out/merged.json") <(jq -S "$verdicts" "$WORK/local.json")
[ "$(cat "$WORK/out/merge.rc")" = "$(jq .exit_code "$WORK/local.json")" ]
echo "slurm-smoke: PASS: $total cases in 4 shards, merged once each, verdicts equal to the local run ($(($(date +%s) - started)) s)"
