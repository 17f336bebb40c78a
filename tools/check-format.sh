#!/usr/bin/env bash
# Checks that every C++ file follows .clang-format (clang-format 14, Debian's
# clang-format-14); prints the offending lines and fails otherwise. To fix:
#   git ls-files '*.cpp' '*.hpp' | xargs clang-format-14 -i
set -euo pipefail
cd "$(dirname "$0")/.."
git ls-files -z '*.cpp' '*.hpp' | xargs -0 clang-format-14 --dry-run --Werror
