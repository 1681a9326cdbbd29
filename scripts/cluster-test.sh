#!/usr/bin/env bash
# make cluster-test: deploy/slurm.sbatch, unchanged, on a live single-node Slurm cluster that
# this script starts and stops itself (munged, slurmctld, slurmd as child processes, their
# configuration, state and logs in one temporary folder; no systemd, and the packages' own
# configuration and services in /etc are not used). It runs as root, as CI does.
#
#  1. A 4-task array over a manifest of 48 items (good, failing, missing assets): every item
#     recorded once, the merged outputs byte-identical to an unsharded `ashade batch`, the
#     failing items recorded as failed without failing the array.
#  2. A running task cancelled with scancel and requeued with scontrol requeue: it finishes
#     the rest without rendering again what it had finished.
#  3. Every daemon stopped by pid; `pgrep -f slurm` is empty afterwards.
#
# The options on sbatch's command line (the array's size, one core a task, a fake GPU count
# the node declares) override the script's #SBATCH lines, as a user's would; the script's
# own lines are unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
[ "$(id -u)" -eq 0 ] || { echo "cluster-test: run as root (Slurm's daemons run as root here)" >&2; exit 1; }
bash scripts/setup.sh slurm-wlm munge
bin="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}/debug"
[ -x "$bin/ashade" ] || { echo "cluster-test: no $bin/ashade (make cluster-test builds it)" >&2; exit 1; }
export PATH="$bin:$PATH"

work=$(mktemp -d /tmp/ashade-cluster.XXXXXX)
pids=()
stop() {
    # The jobs first, so that no step outlives its slurmd; then slurmd, slurmctld and munged,
    # each by its pid.
    if [ ${#pids[@]} -ge 3 ]; then
        scancel --full --quiet --user=root 2>/dev/null || true
        for _ in $(seq 100); do
            [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        kill "${pids[i]}" 2>/dev/null || true
        wait "${pids[i]}" 2>/dev/null || true
    done
    pids=()
}
fail() {
    echo "cluster-test: FAILED: $*" >&2
    for log in "$work"/log/*.log; do
        echo "--- $log (last lines)" >&2
        tail -n 15 "$log" >&2 || true
    done
    exit 1
}
trap 'stop; [ -n "${ASHADE_KEEP_CLUSTER:-}" ] || rm -rf "$work"' EXIT
mkdir -p "$work"/{munge,state,spool,log,data}

# munge: a fresh key; --force because it runs as root in a folder it does not own alone.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --foreground --force --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
    --pid-file="$work/munge/pid" --log-file="$work/log/munged.log" --seed-file="$work/munge/seed" \
    >"$work/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/munge/socket" ] && break; sleep 0.1; done
[ -S "$work/munge/socket" ] || fail "munged did not open its socket"

node=$(hostname -s)
cpus=$(nproc)
# Fixed ports, away from the defaults (6817, 6818) a system Slurm would hold; two runs at
# once would need others.
ctl_port=${ASHADE_SLURMCTLD_PORT:-16817}
d_port=${ASHADE_SLURMD_PORT:-16818}
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<EOF
ClusterName=ashade-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctl_port
SlurmdPort=$d_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=10
MinJobAge=3600
GresTypes=gpu
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus Gres=gpu:4 State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
# The node's four GPUs are stand-in files (Slurm drops a GPU without one): the script asks
# for one a task, and ashade draws on lavapipe whatever Slurm hands it.
touch "$work"/gpu{0,1,2,3}
echo "NodeName=$node Name=gpu File=$work/gpu[0-3]" > "$work/gres.conf"

slurmctld -D -i -f "$SLURM_CONF" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$node" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 60); do
    state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.5
done
[ "$state" = idle ] || fail "the node is '${state:-unreachable}', not idle, after 30 s"
echo "cluster-test: slurmctld and slurmd up, node $node idle ($cpus CPUs)"

# A manifest of 48 items: 40 good, 4 failing (a face past the vertices), 4 missing assets.
data="$work/data"
cp assets/models/teapot.obj "$data/teapot.obj"
printf 'v 0 0 0\nf 1 2 3\n' > "$data/bad.obj"
{
    echo '{"defaults": {"size": [48, 36], "modes": ["flat", "phong"]}}'
    for k in $(seq 0 47); do
        case $((k % 12)) in
            5) echo "{\"asset\": \"bad.obj\", \"name\": \"bad$k\"}" ;;
            11) echo "{\"asset\": \"missing$k.obj\"}" ;;
            *) echo "{\"asset\": \"teapot.obj\", \"name\": \"t$k\", \"views\": $((1 + k % 3))}" ;;
        esac
    done
} > "$data/m.jsonl"

# Waits for every task of job $1 to leave the queue; prints each task's state.
wait_job() {
    for _ in $(seq 600); do
        [ -z "$(squeue -h -j "$1" -o %i 2>/dev/null)" ] && break
        sleep 0.5
    done
    [ -z "$(squeue -h -j "$1" -o %i)" ] || fail "job $1 still queued after 5 minutes"
    scontrol -o show job "$1" | sed -n 's/.*ArrayTaskId=\([0-9]*\).*JobState=\([A-Z_]*\).*ExitCode=\([0-9:]*\).*/task \1: \2 (exit \3)/p' | sort -t' ' -k2 -n
}

job=$(cd "$data" && sbatch --parsable --array=0-3 --cpus-per-task=1 --output="$work/log/task-%a.out" \
    "$root/deploy/slurm.sbatch" m.jsonl out)
echo "cluster-test: array job $job submitted (4 tasks over 48 items)"
states=$(wait_job "$job")
echo "$states" | sed 's/^/cluster-test:   /'
[ "$(echo "$states" | grep -c ': COMPLETED (exit 0:0)')" -eq 4 ] || fail "not every task completed: $states"
merge=$(ashade batch "$data/m.jsonl" --out "$data/out" --merge "$data"/out/records-*-of-4.jsonl 2>&1) && code=0 || code=$?
echo "cluster-test: merge: $merge (exit $code)"
[ "$code" -eq 4 ] || fail "the merge exits $code, not 4 (some items failed)"
python3 - "$data/out/records.jsonl" <<'EOF' || fail "the merged records"
import json, sys
records = [json.loads(l) for l in open(sys.argv[1])]
items = sorted(r["item"] for r in records)
assert items == list(range(48)), f"items recorded: {items}"
failed = sorted(r["item"] for r in records if r["status"] == "failed")
expected = [k for k in range(48) if k % 12 in (5, 11)]
assert failed == expected, f"failed items {failed}, expected {expected}"
print(f"cluster-test: 48 items recorded once each, {len(failed)} failed as expected")
EOF
mkdir -p "$work/serial"
cp "$data"/{teapot.obj,bad.obj,m.jsonl} "$work/serial/"
ashade batch "$work/serial/m.jsonl" --out "$work/serial/out" -q && code=0 || code=$?
[ "$code" -eq 4 ] || fail "the unsharded batch exits $code, not 4"
python3 -c "import json,sys; [print(o) for l in open(sys.argv[1]) for o in json.loads(l).get('outputs', [])]" \
    "$data/out/records.jsonl" > "$work/outputs.txt"
compared=0
while read -r o; do
    cmp -s "$data/out/$o" "$work/serial/out/$o" || fail "$o differs from the unsharded run's"
    compared=$((compared + 1))
done < "$work/outputs.txt"
# 40 good items × 2 modes × 1, 2 or 3 views each.
[ "$compared" -eq 144 ] || fail "$compared outputs compared, not 144"
echo "cluster-test: $compared outputs byte-identical to an unsharded ashade batch"

# Cancel a running task midway, requeue it, and check it resumes rather than redoes.
{
    echo '{"defaults": {"size": [256, 192], "modes": ["phong"], "views": 4}}'
    for k in $(seq 0 23); do echo "{\"asset\": \"teapot.obj\", \"name\": \"slow$k\"}"; done
} > "$data/slow.jsonl"
job=$(cd "$data" && sbatch --parsable --array=0-1 --cpus-per-task=1 --output="$work/log/slow-%a.out" \
    "$root/deploy/slurm.sbatch" slow.jsonl slow)
records="$data/slow/records-0-of-2.jsonl"
for _ in $(seq 600); do
    [ -f "$records" ] && [ "$(wc -l < "$records")" -ge 3 ] && break
    sleep 0.2
done
[ -f "$records" ] && [ "$(wc -l < "$records")" -ge 3 ] || fail "task 0 recorded nothing in 2 minutes"
scancel "${job}_0"
for _ in $(seq 100); do
    squeue -h -j "${job}_0" -o %T | grep -q . || break
    sleep 0.2
done
before=$(wc -l < "$records")
[ "$before" -lt 12 ] || fail "task 0 finished all 12 items before it was cancelled: make them slower"
echo "cluster-test: task ${job}_0 cancelled after $before of its 12 items ($(scontrol -o show job "${job}_0" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'))"
stamps=$(python3 -c "
import json, os, sys
for l in open(sys.argv[1]):
    for o in json.loads(l)['outputs']:
        print(o, os.stat(os.path.join(sys.argv[2], o)).st_mtime_ns)" "$records" "$data/slow")
scontrol requeue "${job}_0"
echo "cluster-test: task ${job}_0 requeued"
states=$(wait_job "$job")
echo "$states" | sed 's/^/cluster-test:   /'
[ "$(echo "$states" | grep -c ': COMPLETED (exit 0:0)')" -eq 2 ] || fail "not every task completed after the requeue: $states"
while read -r o t; do
    [ "$(python3 -c "import os, sys; print(os.stat(sys.argv[1]).st_mtime_ns)" "$data/slow/$o")" = "$t" ] \
        || fail "$o was rendered again after the requeue"
done <<< "$stamps"
python3 - "$records" <<'EOF' || fail "the requeued task's records"
import json, sys
ok = [json.loads(l)["item"] for l in open(sys.argv[1]) if json.loads(l)["status"] == "ok"]
assert sorted(ok) == list(range(0, 24, 2)), f"task 0's items recorded ok: {ok}"
print(f"cluster-test: the requeued task finished its 12 items, each recorded ok once")
EOF
echo "cluster-test: $before items finished before the cancel were not rendered again"

stop
if pgrep -f "slurm|$work" >/dev/null; then
    pgrep -af "slurm|$work" >&2
    fail "a process of the test outlived it"
fi
echo "cluster-test: every daemon stopped; passed"
