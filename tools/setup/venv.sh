#!/usr/bin/env bash
# Creates .venv/ from requirements/lock.txt with uv. uv keeps its wheel cache outside the
# work tree and hard-links from it, so a warm re-creation takes seconds even with torch.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
UV_VERSION=0.13.14
TOOLS="$HVIO_CACHE/tools-venv"
if [[ ! -x "$TOOLS/bin/uv" ]] || [[ "$("$TOOLS/bin/uv" --version | cut -d' ' -f2)" != "$UV_VERSION" ]]; then
  log "installing uv $UV_VERSION into $TOOLS"
  python3 -m venv "$TOOLS"
  "$TOOLS/bin/pip" install --quiet "uv==$UV_VERSION"
fi
UV="$TOOLS/bin/uv"
export SSL_CERT_FILE="${SSL_CERT_FILE:-/etc/ssl/certs/ca-certificates.crt}"
export UV_NATIVE_TLS=1 UV_LINK_MODE="${UV_LINK_MODE:-hardlink}"
VENV="$REPO_ROOT/.venv"
LOCK="$REPO_ROOT/requirements/lock.txt"
STAMP="$VENV/.lock-$(sha256sum "$LOCK" | cut -c1-12)"
if [[ -f "$STAMP" ]]; then exit 0; fi
[[ -x "$VENV/bin/python" ]] || "$UV" venv --quiet --python "$(command -v python3)" "$VENV"
log "installing the pinned Python packages into .venv (first time: ~3.5 GB of downloads, torch is the CUDA build)"
"$UV" pip install --quiet --python "$VENV/bin/python" -r "$LOCK"
rm -f "$VENV"/.lock-*; touch "$STAMP"
