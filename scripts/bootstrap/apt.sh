#!/usr/bin/env bash
# Installs the Debian 12 packages the build and tests need. Idempotent: when every package is
# already installed it only asks dpkg and returns in well under a second.
source "$(dirname "$0")/common.sh"

PACKAGES=(
  build-essential cmake ninja-build pkg-config unzip ca-certificates
  libopencv-dev libopencv-contrib-dev libeigen3-dev libgtest-dev nlohmann-json3-dev
  libosmesa6 libegl1 libgl1-mesa-dri
  mono-devel nunit-console libnunit-cil-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

step "apt: installing ${#missing[@]} missing packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
if ! as_root true; then
  die "missing apt permissions: installing packages needs root (or passwordless sudo)." \
      "Run as root, or install them yourself and re-run:" \
      "  sudo apt-get install -y ${missing[*]}"
fi
as_root apt-get update -q || die "apt-get update failed: the Debian package mirror is unreachable." \
  "Check the network to the Debian mirror (or /etc/apt/sources.list) and re-run."
as_root apt-get install -y -q --no-install-recommends "${missing[@]}" \
  || die "apt-get install failed for: ${missing[*]}" \
         "Nothing was half-installed by this script; fix the apt error above and re-run (apt resumes)."
step "apt: done"
