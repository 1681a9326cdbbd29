#!/usr/bin/env bash
# deploy/k8s-indexed-job.yaml checked without a cluster: validated against the Kubernetes
# schema of batch/v1 Job (kubernetes-validate from PyPI, its bundled schemas, strict: an
# unknown field fails), then its container's command run once per completion index, with
# the Job's environment and JOB_COMPLETION_INDEX set as the pod's would be, on a local
# folder standing for the /data volume; the merged records must cover the manifest.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${ASHADE_VENV:-$HOME/.cache/ashade/venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "kubernetes-validate>=1.29"
job=deploy/k8s-indexed-job.yaml
"$venv/bin/kubernetes-validate" --strict --quiet "$job"
echo "k8s-job-test: $job is a valid batch/v1 Job ($("$venv/bin/kubernetes-validate" --version))"

bin="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}/debug"
[ -x "$bin/ashade" ] || { echo "k8s-job-test: no $bin/ashade (make cluster-test builds it)" >&2; exit 1; }
export PATH="$bin:$PATH"
data=$(mktemp -d /tmp/ashade-k8s.XXXXXX)
trap 'rm -rf "$data"' EXIT
cp assets/models/teapot.obj "$data/teapot.obj"
printf 'v 0 0 0\nf 1 2 3\n' > "$data/bad.obj"
{
    echo '{"defaults": {"size": [32, 24], "modes": ["flat"]}}'
    for k in $(seq 0 19); do
        if [ $((k % 7)) -eq 3 ]; then echo "{\"asset\": \"bad.obj\", \"name\": \"bad$k\"}"
        else echo "{\"asset\": \"teapot.obj\", \"name\": \"t$k\"}"; fi
    done
} > "$data/manifest.jsonl"
# The pod's command, environment and completion count, read from the Job itself.
"$venv/bin/python" - "$job" "$data" > "$data/pods.sh" <<'EOF'
import shlex, sys, yaml
job = yaml.safe_load(open(sys.argv[1]))
spec = job["spec"]
container = spec["template"]["spec"]["containers"][0]
mount = container["volumeMounts"][0]["mountPath"]
env = " ".join(f"{e['name']}={shlex.quote(e['value'])}" for e in container.get("env", []))
# The volume's paths, and only those, point at the local folder.
command = " ".join(shlex.quote(c.replace(mount + "/", sys.argv[2] + "/")) for c in container["command"])
for index in range(spec["completions"]):
    print(f"JOB_COMPLETION_INDEX={index} {env} {command}")
print(f"# {spec['completions']}")
EOF
completions=$(sed -n 's/^# //p' "$data/pods.sh")
failed=0
while read -r pod; do
    [[ $pod == \#* ]] && continue
    env -u SLURM_ARRAY_TASK_ID bash -c "$pod" </dev/null >>"$data/pods.log" 2>&1 || failed=$((failed + 1))
done < "$data/pods.sh"
said=$(grep -c "from the Kubernetes Indexed Job" "$data/pods.log" || true)
if [ "$failed" -ne 0 ] || [ "$said" -ne "$completions" ]; then
    cat "$data/pods.log" >&2
    echo "k8s-job-test: FAILED: $failed of $completions pods failed; $said took their shard from the Job" >&2
    exit 1
fi
echo "k8s-job-test: the Job's command ran as its $completions pods would (JOB_COMPLETION_INDEX 0..$((completions - 1)))"
code=0
summary=$(ashade batch "$data/manifest.jsonl" --out "$data/out" --merge "$data"/out/records-*-of-"$completions".jsonl 2>&1) || code=$?
echo "k8s-job-test: merge: $summary (exit $code)"
[ "$code" -eq 4 ] || { echo "k8s-job-test: FAILED: the merge exits $code, not 4 (3 items fail)" >&2; exit 1; }
echo "k8s-job-test: passed"
