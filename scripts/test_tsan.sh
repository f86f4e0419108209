#!/usr/bin/env bash
# Builds the library, pcd_filter and the suites that run threads with ThreadSanitizer in their
# own build directory and runs them: the search pool (TPRF, ROR with 2 threads), the scan
# prefetcher, and pcd_filter --threads 2 end to end (the CLI suite spawns the instrumented
# pcd_filter; a race report makes it exit 66, which fails the test). Any report fails the run.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${ARCFILTER_TSAN_BUILD_DIR:-$root/build-tsan}
"$root/scripts/install_deps.sh"
tests="test_temporal_probabilistic_radius_filter test_ror test_sequence_reader test_pcd_filter"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DARCFILTER_BUILD_TESTS=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_CXX_FLAGS="-fsanitize=thread" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=thread" >/dev/null
# The build lists each suite's tests by running it, so the options apply from here on.
export TSAN_OPTIONS="suppressions=$root/.ci/tsan.supp:halt_on_error=0:exitcode=66"
# shellcheck disable=SC2086
cmake --build "$build" -j "$(nproc)" --target pcd_filter $tests
for t in $tests; do
  echo "== $t (ThreadSanitizer)"
  "$build/test/$t" --gtest_brief=1
done
