# Shared settings for the set-up scripts. Sourced, not run.
# The cache lives outside the work tree so that a fresh clone (CI) reuses slow builds.
set -euo pipefail
HVIO_CACHE="${HVIO_CACHE:-$HOME/.cache/hybrid_vio}"
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
mkdir -p "$HVIO_CACHE"
log() { printf '[setup] %s\n' "$*" >&2; }
# Short content hash, used to key caches by version + flags.
hash_of() { printf '%s' "$*" | sha256sum | cut -c1-12; }
