#!/usr/bin/env bash
# Installs Debian's Chromium for the browser tests of the HTML recordings, if missing.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "chromium is missing; install Debian's chromium package (needs root)" >&2
  exit 0
fi
echo "installing chromium (Debian package) for the browser tests..."
apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
