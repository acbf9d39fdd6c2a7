#!/usr/bin/env bash
# Installs the npm tools the tests use (the Khronos glTF validator) into .deps/npm, exactly as
# pinned, with integrity hashes, by scripts/gltf/package-lock.json. Skips when the lock is unchanged.
source "$(dirname "$0")/common.sh"

SRC="$REPO_ROOT/scripts/gltf"
DEST="$DEPS_DIR/npm"
STAMP="$DEST/.installed"
want=$(cat "$SRC/package.json" "$SRC/package-lock.json" | sha256sum | cut -d' ' -f1)
[ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] && exit 0

command -v npm >/dev/null || die "npm not found: the glTF validator comes from the npm registry." "Install Node.js + npm (apt-get install npm) and re-run."
step "npm: installing the glTF validator into .deps/npm"
mkdir -p "$DEST"
cp "$SRC/package.json" "$SRC/package-lock.json" "$DEST/"
if ! (cd "$DEST" && npm ci --silent --no-audit --no-fund); then
  rm -f "$STAMP"
  die "npm ci failed (see above): no network to the npm registry, or an integrity mismatch." \
      "Check the network to the npm registry and re-run."
fi
echo "$want" > "$STAMP"
