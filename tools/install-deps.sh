#!/usr/bin/env bash
# Installs the Debian packages grainflow builds and tests with, if missing.
# Run as root on Debian bookworm. Quick when everything is there already.
set -euo pipefail
packages=(cmake g++ make pkg-config curl python3
          libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev doctest-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
