#!/usr/bin/env bash
# System packages that pip cannot give, for `make run` and `make test`.
#   run:  graphviz (the `dot` program draws the system diagram as SVG; without it
#         `mmdrake run` writes everything else and says diagram.svg was skipped)
#   test: graphviz, and Debian's chromium (the browser tests of the HTML recordings,
#         headless, driven over the DevTools pipe; no browser is downloaded)
# Installs only what is missing; as root it uses apt-get, otherwise it names the
# packages to install and fails.
set -euo pipefail
what="${1:-test}"
case "$what" in
  run|test) ;;
  *) echo "usage: $0 [run|test]" >&2; exit 2 ;;
esac
need=()
command -v dot >/dev/null 2>&1 || need+=(graphviz)
if [ "$what" = "test" ] && ! command -v chromium >/dev/null 2>&1; then
  need+=(chromium)
fi
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "missing system packages: ${need[*]} (install them: sudo apt-get install ${need[*]})" >&2
  exit 1
fi
echo "installing ${need[*]} (Debian packages)..."
apt-get update -qq >/dev/null
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
  "${need[@]}" >/dev/null
