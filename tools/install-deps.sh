#!/usr/bin/env bash
# Installs the system packages of docker/debian-packages.txt and docker/test-packages.txt with
# apt-get, only when some are missing, then the web viewer's npm packages (three.js, and
# puppeteer-core for its browser test) as server/viewer/package-lock.json pins them, with npm
# (Debian's, when no npm is installed) from the npm registry, only when the lock changed
# (idempotent: a second run changes nothing and takes a second).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
mapfile -t packages < <(grep -hvE '^\s*(#|$)' "$here/docker/debian-packages.txt" \
  "$here/docker/test-packages.txt")
# npm: Debian's package unless an npm (e.g. with another nodejs build) is already there.
command -v npm >/dev/null || packages+=(npm)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#packages[@]} packages installed"
else
  echo "deps: installing ${missing[*]}"
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null; then sudo="sudo"; else
      echo "deps: not root and no sudo; install as root: apt-get install ${missing[*]}" >&2
      exit 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The viewer's npm packages, exactly as the lock file pins them (npm ci). npm keeps a copy of
# the lock in node_modules/.package-lock.json: equal means installed.
viewer="$here/server/viewer"
if cmp -s <(grep -v '"lockfileVersion"\|"requires"' "$viewer/package-lock.json" | grep '"resolved"\|"integrity"') \
          <(grep -v '"lockfileVersion"\|"requires"' "$viewer/node_modules/.package-lock.json" 2>/dev/null | grep '"resolved"\|"integrity"'); then
  echo "deps: viewer npm packages installed"
else
  echo "deps: npm ci in server/viewer (three.js, puppeteer-core)"
  (cd "$viewer" && npm ci --no-audit --no-fund --loglevel=error)
fi
