#!/usr/bin/env bash
# Lightbone's whole test run, from a fresh Debian 12 machine to ctest's verdict:
#   1. deploy/install-deps.sh            Debian packages (quiet when all are there)
#   2. scripts/fetch-data.sh             sample data into $LIGHTBONE_DATA (default ./data)
#   3. cmake configure + build -j2       into $LIGHTBONE_BUILD (default ./build), with ccache
#   4. ctest --output-on-failure -j2     unit + integration tests
# Exits with ctest's exit code (or the failing step's). CI runs it as `bash .ci/run`.
#
# Environment:
#   LIGHTBONE_DATA        sample data folder (default <repo>/data)
#   LIGHTBONE_BUILD       build folder (default <repo>/build)
#   LIGHTBONE_SHARED      shared folder with the labelled catalogue (default <repo>/../shared
#                         when it exists); only ever read
#   LIGHTBONE_JOBS        parallel build and test jobs (default 2)
#   LIGHTBONE_CMAKE_ARGS  extra arguments for the cmake configure step
#   CTEST_ARGS            extra arguments for ctest (e.g. "-L unit" or "-R stack")
#   CCACHE_DIR            compiler cache (default ~/.cache/ccache, kept across runs)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"

JOBS="${LIGHTBONE_JOBS:-2}"
BUILD="${LIGHTBONE_BUILD:-$REPO/build}"
export LIGHTBONE_DATA="${LIGHTBONE_DATA:-$REPO/data}"
if [ -z "${LIGHTBONE_SHARED:-}" ] && [ -d "$REPO/../shared" ]; then
  LIGHTBONE_SHARED="$(cd "$REPO/../shared" && pwd)"
fi
[ -n "${LIGHTBONE_SHARED:-}" ] && export LIGHTBONE_SHARED

RUN_START=$SECONDS
STEP_START=$SECONDS
FIRST_SECTION=1
section() {  # section TITLE: a clear header, after the time the previous step took
  [ -n "$FIRST_SECTION" ] || echo "    (took $((SECONDS - STEP_START)) s)"
  FIRST_SECTION=""
  STEP_START=$SECONDS
  echo
  echo "==================== $* ===================="
}

section "1/4 dependencies (deploy/install-deps.sh)"
bash "$REPO/deploy/install-deps.sh"
echo "dependencies: ok"

section "2/4 sample data (scripts/fetch-data.sh -> $LIGHTBONE_DATA)"
bash "$REPO/scripts/fetch-data.sh" "$LIGHTBONE_DATA"
echo "data: $(find "$LIGHTBONE_DATA/furniture" -name '*.obj' 2>/dev/null | wc -l) furniture OBJ," \
     "$(find "$LIGHTBONE_DATA/cgal" -name '*.off' 2>/dev/null | wc -l) CGAL OFF"
if [ -n "${LIGHTBONE_SHARED:-}" ]; then
  echo "shared: $LIGHTBONE_SHARED (read only)"
else
  echo "shared: none (tests that need the labelled catalogue will say so)"
fi

section "3/4 configure + build (-j$JOBS -> $BUILD)"
# ccache: paths relative to the checkout so that another clone (CI) hits the same cache.
export CCACHE_BASEDIR="$REPO"
export CCACHE_NOHASHDIR=1
if [ -z "${CCACHE_DIR:-}" ]; then
  if mkdir -p "${HOME:-/root}/.cache/ccache" 2>/dev/null && [ -w "${HOME:-/root}/.cache/ccache" ]; then
    export CCACHE_DIR="${HOME:-/root}/.cache/ccache"
  else
    export CCACHE_DIR="$BUILD/.ccache"
  fi
fi
if command -v ccache >/dev/null; then ccache -z >/dev/null 2>&1 || true; fi
mkdir -p "$BUILD"
# shellcheck disable=SC2086  # LIGHTBONE_CMAKE_ARGS is a list of words on purpose
if ! cmake -S "$REPO" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      ${LIGHTBONE_CMAKE_ARGS:-} >"$BUILD/configure.log" 2>&1; then
  tail -n 60 "$BUILD/configure.log"
  echo "configure FAILED (full log: $BUILD/configure.log)"
  exit 1
fi
echo "configure: ok (log: $BUILD/configure.log)"
if ! cmake --build "$BUILD" -j"$JOBS" >"$BUILD/build.log" 2>&1; then
  # The first errors matter most; then the tail for context.
  grep -n -m 40 -E 'error|Error [0-9]' "$BUILD/build.log" || true
  echo "----- last lines of the build log -----"
  tail -n 60 "$BUILD/build.log"
  echo "build FAILED (full log: $BUILD/build.log)"
  exit 1
fi
warnings="$(grep -c 'warning:' "$BUILD/build.log" || true)"
echo "build: ok, $warnings warning lines (log: $BUILD/build.log)"
bins=()
for f in "$BUILD"/bin/*; do [ -f "$f" ] && [ -x "$f" ] && bins+=("$(basename "$f")"); done
echo "binaries: ${bins[*]:-none}"
if command -v ccache >/dev/null; then
  ccache -s 2>/dev/null | grep -E 'Hits|Misses' | head -n 2 | sed 's/^/ccache: /' || true
fi

section "4/4 tests (ctest -j$JOBS)"
export LIGHTBONE_BIN="$BUILD/bin"
# Tests never need a terminal: stdin is closed.
rc=0
STAMP="$BUILD/.tests-started"
: >"$STAMP"
# shellcheck disable=SC2086  # CTEST_ARGS is a list of words on purpose
ctest --test-dir "$BUILD" --output-on-failure -j"$JOBS" ${CTEST_ARGS:-} </dev/null || rc=$?
# The shared folder is read only for everyone (and in CI): no test may write there.
if [ -n "${LIGHTBONE_SHARED:-}" ]; then
  written="$(find "$LIGHTBONE_SHARED" -newer "$STAMP" 2>/dev/null | head -n 5)"
  if [ -n "$written" ]; then
    echo "tests wrote into the read-only shared folder $LIGHTBONE_SHARED:"
    echo "$written"
    [ "$rc" -ne 0 ] || rc=1
  fi
fi
echo "    (tests took $((SECONDS - STEP_START)) s; whole run $((SECONDS - RUN_START)) s)"
exit "$rc"
