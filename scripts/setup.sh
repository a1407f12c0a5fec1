#!/usr/bin/env bash
# Installs everything cadon-viz needs on a fresh Debian machine: system
# libraries (open3d's libusb/libGL, Chromium for the browser tests), a virtual
# environment in .venv and the package with its pinned dependencies.
#   scripts/setup.sh          runtime only
#   scripts/setup.sh --test   plus the test dependencies and Chromium
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
want_test=0
[ "${1:-}" = "--test" ] && want_test=1

apt_pkgs=(libusb-1.0-0 libgl1 libegl1 libgomp1)
[ $want_test = 1 ] && apt_pkgs+=(chromium)
missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" != 0 ] && SUDO="sudo"
  echo "setup: installing system packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null 2>&1 || {
    $SUDO apt-get update -q >/dev/null
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
  }
fi

stamp="$VENV/.cadon-installed-$want_test"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
  extra=""
  [ $want_test = 1 ] && extra="[test]"
  echo "setup: installing cadon-viz$extra into $VENV (the first time takes a few minutes)"
  "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  "$VENV/bin/python" -m pip install -q -e ".$extra"
  touch "$stamp"
fi
