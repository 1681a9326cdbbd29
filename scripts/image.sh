#!/usr/bin/env bash
# make image: deploy/Containerfile built with buildah and run with podman, contacting no
# image registry. The base is Debian 12 made here by debootstrap from Debian's mirror (once,
# kept as localhost/debian-bookworm-debootstrap:12) and put in place of the Containerfile's
# FROM (buildah's --from); ASHADE_IMAGE_BASE=debian:12-slim uses the registry's instead.
# Then `podman run` renders the canonical scene and runs `ashade conform` inside; the PNG
# must equal the host build's bytes.
#
# podman runs with runc and explicit limits, buildah's RUN steps with --isolation chroot:
# the sandboxes this is tested in refuse what podman asks by default (raising
# RLIMIT_NOFILE and RLIMIT_NPROC, and crun's check of the cgroup layout), and elsewhere
# these work as well. The binary is built on the host, so the host's glibc must be no
# newer than Debian 12's (2.36): build on Debian 12, as here.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh buildah podman debootstrap runc
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/ashade/target}"
echo "image: building the release binary (several minutes the first time)" >&2
cargo build --release --locked -p ashade-cli
base="${ASHADE_IMAGE_BASE:-localhost/debian-bookworm-debootstrap:12}"
context=$(mktemp -d /tmp/ashade-image.XXXXXX)
trap 'rm -rf "$context"' EXIT
pull=missing
if [ "$base" = localhost/debian-bookworm-debootstrap:12 ]; then
    pull=never
    if ! podman image exists "$base"; then
        echo "image: debootstrap of Debian 12 (minbase) into $context/rootfs" >&2
        debootstrap --variant=minbase bookworm "$context/rootfs" http://deb.debian.org/debian >/dev/null
        tar -C "$context/rootfs" -c . | podman import --quiet - "$base" >/dev/null
        rm -rf "$context/rootfs"
    fi
fi
cp "$CARGO_TARGET_DIR/release/ashade" deploy/Containerfile "$context/"
buildah build --quiet --pull="$pull" --isolation chroot --from "$base" \
    -f "$context/Containerfile" -t localhost/ashade:latest "$context" >/dev/null
size=$(podman image inspect localhost/ashade:latest --format '{{.Size}}')
echo "image: localhost/ashade:latest built from $base, $((size / 1000000)) MB"

# The open-file limit is the host's own; the process limit one that sandboxes let a
# container's init set (the host's own was refused here).
run=(podman --runtime runc run --rm --ulimit "nofile=$(ulimit -n):$(ulimit -Hn)"
     --ulimit nproc=16384:16384 -v "$context:/out")
"${run[@]}" -e ASHADE_DEVICE=llvmpipe localhost/ashade:latest render --quiet -o /out/container.png
# Both on lavapipe, from the same Mesa (Debian 12's), whatever GPU the host has.
ASHADE_DEVICE=llvmpipe "$CARGO_TARGET_DIR/release/ashade" render --quiet -o "$context/host.png"
cmp "$context/container.png" "$context/host.png" \
    || { echo "image: FAILED: the container's PNG differs from the host build's" >&2; exit 1; }
echo "image: podman run ... render: the canonical scene's PNG equals the host build's bytes ($(stat -c %s "$context/host.png") B)"
"${run[@]}" localhost/ashade:latest conform --out /out/conform > "$context/conform.txt" \
    || { tail -5 "$context/conform.txt" >&2; echo "image: FAILED: ashade conform inside the image" >&2; exit 1; }
echo "image: podman run ... conform: $(grep -E "^[0-9]+ cases:" "$context/conform.txt")"
