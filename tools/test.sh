#!/usr/bin/env bash
# Builds grainflow and runs the whole test suite: the release build, then the
# same tests under AddressSanitizer + UndefinedBehaviorSanitizer. The
# PostgreSQL cases (ctest store_postgres, multi_node) start a throw-away
# server of their own with pg_virtualenv and drop it when they end.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
# The C++ sources in the style of .clang-format.
bash tools/check-format.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j2
ctest --test-dir build --output-on-failure -j2
# The web page in headless Chromium against the release binary (tests/browser/run.sh).
bash tests/browser/run.sh build/grainflow
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRAINFLOW_SANITIZE=ON
cmake --build build-asan -j2
ctest --test-dir build-asan --output-on-failure -j2
# ThreadSanitizer: the queue and worker tests (tests/tsan.supp says what it
# suppresses and why; docs/reliability.md).
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRAINFLOW_TSAN=ON
cmake --build build-tsan -j2 --target test_store test_api
# The restart case waits 60 s for a 400-period run, which TSan's slowdown
# can exceed on 2 cores; the release and ASan builds run it.
export TSAN_OPTIONS="suppressions=$PWD/tests/tsan.supp halt_on_error=1 second_deadlock_stack=1"
build-tsan/test_store
# The same store cases on PostgreSQL (a throw-away server, tools/with_postgres.sh).
bash tools/with_postgres.sh build-tsan/test_store -tse=sqlite
build-tsan/test_api -tce='*runs again after a restart*'
unset TSAN_OPTIONS
# libFuzzer (clang): each target 20 s on its committed seed corpus (fuzz/README.md).
bash fuzz/run.sh 20
