#!/usr/bin/env bash
# The first run on a fresh program cache says on stderr that it compiles the OpenCL kernels,
# for which device and where they are cached, with a line per program; a second run, on the
# now warm cache, prints none of it.
# Usage: test_first_run.sh RAYONET_BINARY
set -euo pipefail
rayonet="$1"
cache="$(mktemp -d)"
trap 'rm -rf "$cache"' EXIT
first=$(RAYONET_CACHE_DIR="$cache" "$rayonet" selftest 2>&1 >/dev/null)
echo "first run, stderr:"
echo "$first"
grep -q "^rayonet: compiling OpenCL kernels for .* (one time: cached in $cache/programs)$" <<<"$first"
grep -q "^rayonet:   program 1: selftest.cl compiled in [0-9.]* s$" <<<"$first"
second=$(RAYONET_CACHE_DIR="$cache" "$rayonet" selftest 2>&1 >/dev/null)
echo "second run, stderr:"
echo "$second"
if grep -q "compil" <<<"$second"; then
  echo "the warm cache still compiled"
  exit 1
fi
