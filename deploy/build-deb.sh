#!/usr/bin/env bash
# Builds the Debian package uwb-rtls_<version>_amd64.deb of a preset (default: `default`, -O2) with only
# the targets it holds, then CPack (cmake/UwbPackage.cmake). Same package as
# `cmake --build --preset PRESET --target package`, which builds the whole tree first.
#   deploy/build-deb.sh [PRESET]   ->  build/<preset>/uwb-rtls_<version>_amd64.deb (path printed)
# Needs dpkg-dev (dpkg-shlibdeps computes the dependencies) and, for the dashboard, npm (web/).
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-default}
cmake --preset "$preset" >/dev/null
build=$(sed -n 's/^CMAKE_CACHEFILE_DIR:INTERNAL=//p' "build/$preset/CMakeCache.txt")
targets=(uwbd uwbctl uwbsim uwb_deb_changelog)
if grep -q '^UWB_HELP2MAN:FILEPATH=/' "$build/CMakeCache.txt"; then targets+=(uwb_man_pages); fi
if grep -q '^UWB_BUILD_WEB:BOOL=ON$' "$build/CMakeCache.txt"; then targets+=(web); fi
if grep -q '^UWB_GRPC_PYTHON_PLUGIN:FILEPATH=/' "$build/CMakeCache.txt"; then targets+=(uwb_client_python); fi
cmake --build --preset "$preset" -j "$(nproc)" --target "${targets[@]}"
(cd "$build" && cpack -G DEB --config CPackConfig.cmake >/dev/null)
version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build/CMakeCache.txt")
deb="$build/uwb-rtls_${version}_$(dpkg --print-architecture).deb"
[ -f "$deb" ] || { echo "build-deb: $deb was not made" >&2; exit 1; }
echo "$deb"
