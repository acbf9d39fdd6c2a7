#!/usr/bin/env bash
# Brings a fresh Debian 12 machine to the point where `make build` works. Idempotent: each step
# checks for itself and returns at once when its work is already done.
source "$(dirname "$0")/common.sh"
here="$(dirname "$0")"

command -v cargo >/dev/null || [ -x "$HOME/.cargo/bin/cargo" ] \
  || die "cargo (Rust) not found: the zenoh shim is built with it." \
         "Install Rust with rustup (or apt-get install cargo, Rust >= 1.75) and re-run."

# The zenoh shim's first cargo build is minutes of CPU while apt and pip mostly wait on downloads:
# it starts now, and the build's own cargo call (native_plugin/cmake/ZenohShim.cmake, the same
# command) waits for it on cargo's lock and finds the work done. A failure here is only lost time:
# that call builds again and shows the error.
SHIM_LIB="$REPO_ROOT/build/cargo/release/libvrprop_zenoh_shim.a"
if [ ! -f "$SHIM_LIB" ]; then
  mkdir -p "$REPO_ROOT/build"
  step "zenoh shim: cargo build started in the background (log: build/cargo-early.log)"
  ( cd "$REPO_ROOT/native_plugin/zenoh_shim" && PATH="$HOME/.cargo/bin:$PATH" nohup cargo build --release --locked \
      --manifest-path "$REPO_ROOT/native_plugin/zenoh_shim/Cargo.toml" --target-dir "$REPO_ROOT/build/cargo" \
      > "$REPO_ROOT/build/cargo-early.log" 2>&1 & )
fi

bash "$here/apt.sh"
bash "$here/onnxruntime.sh"
bash "$here/npm.sh"
bash "$here/venv.sh"
