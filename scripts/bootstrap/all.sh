#!/usr/bin/env bash
# Brings a fresh Debian 12 machine to the point where `make build` works. Idempotent: each step
# checks for itself and returns at once when its work is already done.
source "$(dirname "$0")/common.sh"
here="$(dirname "$0")"

command -v cargo >/dev/null || [ -x "$HOME/.cargo/bin/cargo" ] \
  || die "cargo (Rust) not found: the zenoh shim is built with it." \
         "Install Rust with rustup (or apt-get install cargo, Rust >= 1.75) and re-run."

bash "$here/apt.sh"
bash "$here/onnxruntime.sh"
bash "$here/npm.sh"
bash "$here/venv.sh"
