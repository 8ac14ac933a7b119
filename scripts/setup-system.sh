#!/usr/bin/env bash
# System packages that pip cannot give. `run`: none yet; `test`: Debian's Chromium for
# the browser tests of the HTML recordings. Installs only what is missing.
set -euo pipefail
what="${1:-test}"
need=()
if [ "$what" = "test" ] && ! command -v chromium >/dev/null 2>&1; then
  need+=(chromium)
fi
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "missing system packages: ${need[*]} (install them with apt-get as root)" >&2
  exit 1
fi
echo "installing ${need[*]} (Debian packages)..."
apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
