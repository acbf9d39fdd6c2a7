#!/usr/bin/env bash
# Creates .venv/ and installs the python package (editable) with its dependencies, pinned by
# python/constraints.txt. Skips everything when the inputs are unchanged since the last success.
source "$(dirname "$0")/common.sh"

VENV="$REPO_ROOT/.venv"
STAMP="$VENV/.vrprop-installed"
inputs_hash=$(cat "$REPO_ROOT/python/pyproject.toml" "$REPO_ROOT/python/constraints.txt" "$REPO_ROOT/VERSION" | sha256sum | cut -d' ' -f1)
[ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$inputs_hash" ] && exit 0

PY=${PYTHON:-python3}
command -v "$PY" >/dev/null || die "python3 not found on PATH." "Install Python 3.11+ (apt-get install python3 python3-venv) and re-run."

# A venv left broken by an interrupted creation is removed rather than trusted.
if [ -d "$VENV" ] && ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
  note "removing broken $VENV"; rm -rf "$VENV"
fi
if [ ! -d "$VENV" ]; then
  step "venv: creating .venv with $("$PY" --version)"
  "$PY" -m venv "$VENV" || { rm -rf "$VENV"; die "python -m venv failed." "Install python3-venv (apt-get install python3-venv) and re-run."; }
fi

pip_failed() {
  rm -f "$STAMP"
  die "pip install failed (see the pip error above)." \
      "If it says it cannot reach the index: check the network to PyPI (and any PIP_INDEX_URL), then re-run;" \
      "packages already downloaded stay in pip's cache, so a re-run resumes."
}

step "venv: installing python/ (editable) and its dependencies (torch is ~3 GB the first time)"
"$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
# Lines about what is already there are noise on a re-run; downloads and progress stay visible.
if ! "$VENV/bin/python" -m pip install --progress-bar on -c "$REPO_ROOT/python/constraints.txt" -e "$REPO_ROOT/python[dev]" \
     | { grep --line-buffered -v '^Requirement already satisfied' || true; }; then
  pip_failed
fi
# pyrender pins a PyOpenGL that cannot render offscreen; its real dependencies are in pyproject.toml.
if ! "$VENV/bin/python" -m pip install -q --no-deps -c "$REPO_ROOT/python/constraints.txt" pyrender; then
  pip_failed
fi
echo "$inputs_hash" > "$STAMP"
step "venv: ready"
