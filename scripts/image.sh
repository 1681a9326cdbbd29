#!/usr/bin/env bash
# make image: deploy/Containerfile built with buildah and run with podman, contacting no
# image registry. The base is Debian 12 made here by debootstrap from Debian's mirror (once,
# kept as localhost/debian-bookworm-debootstrap:12) and put in place of the Containerfile's
# FROM (buildah's --from); ASHADE_IMAGE_BASE=debian:12-slim uses the registry's instead.
# Then `podman run` renders the canonical scene and runs `ashade conform` inside; the PNG
# must equal the host build's bytes.
#
# On machines whose sandbox refuses what podman asks by default (here: raising
# RLIMIT_NOFILE and RLIMIT_NPROC, and crun's check of the cgroup layout), it runs with runc
# and limits the sandbox allows; buildah's RUN steps use --isolation chroot.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh buildah podman debootstrap runc
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}"
echo "image: building the release binary (several minutes the first time)" >&2
cargo build --release --locked -p ashade-cli
base="${ASHADE_IMAGE_BASE:-localhost/debian-bookworm-debootstrap:12}"
if [ "$base" = localhost/debian-bookworm-debootstrap:12 ] && ! podman image exists "$base"; then
    rootfs=$(mktemp -d /tmp/ashade-rootfs.XXXXXX)
    echo "image: debootstrap of Debian 12 (minbase) into $rootfs" >&2
    debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian >/dev/null
    tar -C "$rootfs" -c . | podman import --quiet - "$base" >/dev/null
    rm -rf "$rootfs"
fi
context=$(mktemp -d /tmp/ashade-image.XXXXXX)
trap 'rm -rf "$context"' EXIT
cp "$CARGO_TARGET_DIR/release/ashade" deploy/Containerfile "$context/"
buildah build --quiet --pull=never --isolation chroot --from "$base" \
    -f "$context/Containerfile" -t localhost/ashade:latest "$context" >/dev/null
size=$(podman image inspect localhost/ashade:latest --format '{{.Size}}')
echo "image: localhost/ashade:latest built from $base, $((size / 1000000)) MB"

# The open-file limit is the host's own; the process limit one this sandbox lets a
# container's init set (it refused 65536 and above, the host's included).
run=(podman --runtime runc run --rm --ulimit "nofile=$(ulimit -n):$(ulimit -Hn)"
     --ulimit nproc=16384:16384 -v "$context:/out")
"${run[@]}" localhost/ashade:latest render --quiet -o /out/container.png
"$CARGO_TARGET_DIR/release/ashade" render --quiet -o "$context/host.png"
cmp "$context/container.png" "$context/host.png" \
    || { echo "image: FAILED: the container's PNG differs from the host build's" >&2; exit 1; }
echo "image: podman run ... render: the canonical scene's PNG equals the host build's bytes ($(stat -c %s "$context/host.png") B)"
"${run[@]}" localhost/ashade:latest conform --out /out/conform > "$context/conform.txt" \
    || { tail -5 "$context/conform.txt" >&2; echo "image: FAILED: ashade conform inside the image" >&2; exit 1; }
echo "image: podman run ... conform: $(grep -E "^[0-9]+ cases:" "$context/conform.txt")"
