#!/usr/bin/env bash
# Interleaved A/B of two ashade binaries on the canonical 1080p turntable: each round runs
# OLD then NEW (the order swapped every other round), and prints each run's "median render"
# and, at the end, the median over the rounds of each and the ratio NEW / OLD. SCENE, if
# given, is turned instead of the canonical scene (at 1080p, 256 stacks, in MODE).
#   bash lab/turntable-ab.sh OLD NEW [ROUNDS] [MODE] [SCENE]
set -euo pipefail
old=$1 new=$2 rounds=${3:-7} mode=${4:-blinn-phong} scene=${5:-}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() {
    "$1" render $scene --quiet --turntable 24 --size 1920x1080 --tessellation 256 --mode "$mode" \
        -o "$out/f-{:02}.png" | sed -n 's/.*median render \([0-9.]*\) ms.*/\1/p'
}
a=() b=()
for r in $(seq "$rounds"); do
    if (( r % 2 )); then x=$(run "$old"); y=$(run "$new"); else y=$(run "$new"); x=$(run "$old"); fi
    echo "round $r: old $x ms, new $y ms"
    a+=("$x") b+=("$y")
done
python3 - "${a[*]}" "${b[*]}" <<'EOF'
import statistics, sys
a, b = (list(map(float, s.split())) for s in sys.argv[1:3])
ma, mb = statistics.median(a), statistics.median(b)
print(f"median render: old {ma:.1f} ms (range {min(a):.1f}-{max(a):.1f}), new {mb:.1f} ms (range {min(b):.1f}-{max(b):.1f}), new/old {mb / ma:.3f}")
EOF
