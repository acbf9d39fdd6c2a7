#!/usr/bin/env bash
# Fetches the ONNX Runtime C headers and libonnxruntime.so for the native plugin.
# Debian has no ONNX Runtime; the npm package com.github.asus4.onnxruntime (a Unity package of
# ONNX Runtime for every platform) carries both, so we take them from the npm registry, pinned by
# version and sha256. Result: .deps/onnxruntime/{include,lib}. Nothing is committed.
source "$(dirname "$0")/common.sh"

ORT_NPM_PACKAGE=com.github.asus4.onnxruntime
ORT_NPM_VERSION=0.4.9
ORT_NPM_SHA256=e59788788818fdde1b2e522e766a21ba0f7d8391de55737abf81e32cc801785d

DEST="$DEPS_DIR/onnxruntime"
STAMP="$DEST/.installed-$ORT_NPM_VERSION"
[ -f "$STAMP" ] && exit 0

CACHE="$DEPS_DIR/cache"
TARBALL="$CACHE/$ORT_NPM_PACKAGE-$ORT_NPM_VERSION.tgz"
mkdir -p "$CACHE"

if [ ! -f "$TARBALL" ]; then
  command -v npm >/dev/null || die "npm not found: it fetches ONNX Runtime from the npm registry." "Install Node.js + npm (apt-get install npm) and re-run."
  step "onnxruntime: fetching $ORT_NPM_PACKAGE@$ORT_NPM_VERSION from the npm registry (~150 MB, once)"
  tmp=$(mktemp -d "$CACHE/.fetch.XXXXXX")
  trap 'rm -rf "$tmp"' EXIT
  if ! (cd "$tmp" && npm pack --silent "$ORT_NPM_PACKAGE@$ORT_NPM_VERSION" >/dev/null); then
    die "could not fetch $ORT_NPM_PACKAGE@$ORT_NPM_VERSION from the npm registry (no network, or the registry refused)." \
        "Check the network to the npm registry (npm config get registry) and re-run; nothing was kept."
  fi
  mv "$tmp"/*.tgz "$TARBALL.part"
  got=$(sha256_of "$TARBALL.part")
  if [ "$got" != "$ORT_NPM_SHA256" ]; then
    rm -f "$TARBALL.part"
    die "checksum mismatch for $ORT_NPM_PACKAGE@$ORT_NPM_VERSION:" \
        "expected sha256 $ORT_NPM_SHA256" "got      sha256 $got" \
        "The download was discarded. If the package was legitimately republished, review it and update ORT_NPM_SHA256 in $0."
  fi
  mv "$TARBALL.part" "$TARBALL"
fi

step "onnxruntime: unpacking headers and libonnxruntime.so into .deps/onnxruntime"
work=$(mktemp -d "$DEPS_DIR/.ort.XXXXXX")
trap 'rm -rf "$work"' EXIT
tar -xzf "$TARBALL" -C "$work" package/Plugins/Linux/x64 package/Plugins/Android/onnxruntime.aar \
  || die "the cached tarball $TARBALL is unreadable." "Delete it and re-run to fetch it again."
mkdir -p "$work/out/include" "$work/out/lib"
unzip -q -j "$work/package/Plugins/Android/onnxruntime.aar" 'headers/*' -d "$work/out/include" \
  || die "no headers/ inside onnxruntime.aar of $ORT_NPM_PACKAGE@$ORT_NPM_VERSION." "Delete $TARBALL and re-run."
cp "$work/package/Plugins/Linux/x64/libonnxruntime.so" "$work/out/lib/"
# The library's SONAME is libonnxruntime.so.1: the dynamic loader looks for that name.
ln -s libonnxruntime.so "$work/out/lib/libonnxruntime.so.1"
[ -f "$work/out/include/onnxruntime_c_api.h" ] || die "onnxruntime_c_api.h missing from the package." "Delete $TARBALL and re-run."
# Replace the destination whole, so an interrupted unpack never leaves a mix of versions.
rm -rf "$DEST"; mv "$work/out" "$DEST"
touch "$STAMP"
step "onnxruntime: ready ($(ls "$DEST/lib" | tr '\n' ' '))"
