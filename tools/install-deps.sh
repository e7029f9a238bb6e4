#!/bin/sh
# Installs what FRAME needs and is missing, non-interactively: Debian packages
# with apt-get (as root), then npm packages pinned by the lock files of web/
# and tools/. Quiet when everything is present.
set -eu
DEB=$(sed -n '/^[a-z0-9]/p' "$(dirname "$0")/packages.deb" | tr -s ' \n' '  ')
[ -n "${FRAME_EXTRA_DEB:-}" ] && DEB="$DEB $FRAME_EXTRA_DEB"
command -v npm >/dev/null 2>&1 || DEB="$DEB nodejs npm"
if [ "${FRAME_BROWSER_TESTS:-1}" = 1 ] && [ -f web/package.json ]; then
  command -v chromium >/dev/null 2>&1 || DEB="$DEB chromium"
fi

missing=""
for p in $DEB; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "installing Debian packages:$missing"
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; else SUDO=; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get install -y -q --no-install-recommends $missing </dev/null ||
    { $SUDO apt-get update -q </dev/null && $SUDO apt-get install -y -q --no-install-recommends $missing </dev/null; }
fi

for d in tools web; do
  if [ -f "$d/package.json" ] && { [ ! -d "$d/node_modules" ] || [ "$d/package-lock.json" -nt "$d/node_modules/.package-lock.json" ]; }; then
    echo "installing npm packages in $d/"
    (cd "$d" && npm ci --no-audit --no-fund --loglevel=error </dev/null)
  fi
done
