# Shared helpers for the bootstrap scripts: progress lines and fatal errors that say what to do.
# Sourced, not executed.
set -euo pipefail

REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
DEPS_DIR="$REPO_ROOT/.deps"          # fetched third-party files and stamps (git-ignored)

step() { printf '\033[1;34m==>\033[0m [%s] %s\n' "$(date +%T)" "$*" >&2; }  # the time: where set-up spends it
note() { printf '    %s\n' "$*" >&2; }
die()  { printf '\033[1;31merror:\033[0m %s\n' "$1" >&2; shift; for l in "$@"; do printf '       %s\n' "$l" >&2; done; exit 1; }

# Run a command as root: directly when we are root, through sudo -n otherwise.
as_root() {
  if [ "$(id -u)" = 0 ]; then "$@"
  elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo -n "$@"
  else return 126
  fi
}

sha256_of() { sha256sum "$1" | cut -d' ' -f1; }
