#!/usr/bin/env bash
# Installs the system packages ashade needs (and those named as arguments), only those missing, so it is safe to run every
# time (the Makefile does). Debian/Ubuntu only; elsewhere it prints what to install.
#   lavapipe (Mesa's CPU Vulkan driver) ....... mesa-vulkan-drivers
#   the Vulkan loader ......................... libvulkan1
#   VK_LAYER_KHRONOS_validation ............... vulkan-validationlayers
#   the shader compiler (shaderc's glslc) ..... glslc
#   spirv-val, to check the SPIR-V ........... spirv-tools
# With ASHADE_SHADERC=crate (the `shaderc-crate` feature) it also installs what building
# shaderc from source needs: cmake, g++, python3, ninja-build.
set -euo pipefail

# Extra packages a target needs (make cluster-test: slurm-wlm munge) come as arguments.
packages=(mesa-vulkan-drivers libvulkan1 vulkan-validationlayers glslc spirv-tools "$@")
if [ "${ASHADE_SHADERC:-glslc}" = crate ]; then
  packages+=(cmake g++ python3 ninja-build)
fi

if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "setup: not a Debian-like system; install: the Vulkan loader, lavapipe or a GPU driver, the validation layers, and shaderc's glslc" >&2
  exit 0
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup: installing ${missing[*]} with apt-get (about half a minute)" >&2
if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "setup: need root to install: ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: installed ${missing[*]}" >&2
