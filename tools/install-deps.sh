#!/usr/bin/env bash
# Installs the Debian packages grainflow builds and tests with, if missing.
# Run as root on Debian bookworm. Quick when everything is there already.
set -euo pipefail
packages=(cmake g++ make pkg-config curl python3
          libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libpq-dev  # the service
          doctest-dev libyaml-cpp-dev libvalijson-dev  # the tests alone (tests/CMakeLists.txt)
          postgresql postgresql-common  # the PostgreSQL store's tests (pg_virtualenv)
          nginx-light               # the deployment test behind nginx (tests/nginx_front.py)
          clang libclang-rt-14-dev  # clang: the libFuzzer build (fuzz/run.sh)
          clang-format-14           # the format check (tools/check-format.sh)
          chromium                  # the browser test of the web page (tests/browser)
          lammps python3-vtk9 python3-pandas python3-ase)  # the readers of the file formats (tests/formats)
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
# The browser test's driver, playwright-core, from tests/browser/package-lock.json
# (Node.js and npm from Debian where the machine has none).
if ! command -v npm >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
if [ ! -d "$(dirname "$0")/../tests/browser/node_modules/playwright-core" ]; then
  (cd "$(dirname "$0")/../tests/browser" && npm ci --no-audit --no-fund --loglevel=error)
fi
