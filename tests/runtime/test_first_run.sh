#!/usr/bin/env bash
# The first run on a fresh program cache says on stderr that it compiles the OpenCL kernels,
# for which device and where they are cached, with a line per program; a second run, on the
# now warm cache, prints none of it. On PoCL, the kernels run the generic work-group functions
# that the program build compiled: no kernel is compiled again at its first launch.
# Usage: test_first_run.sh RAYONET_BINARY
set -euo pipefail
rayonet="$1"
cache="$(mktemp -d)"
trap 'rm -rf "$cache"' EXIT
# Fresh caches of both kinds, PoCL's inside ours, and PoCL's specialisation left to rayonet.
unset POCL_WORK_GROUP_SPECIALIZATION
export POCL_CACHE_DIR="$cache/pocl"
first=$(RAYONET_CACHE_DIR="$cache" "$rayonet" selftest 2>&1 >/dev/null)
echo "first run, stderr:"
echo "$first"
grep -q "^rayonet: compiling OpenCL kernels for .* (one time: cached in $cache/programs)$" <<<"$first"
grep -q "^rayonet:   program 1: selftest.cl compiled in [0-9.]* s$" <<<"$first"
# PoCL keeps a kernel's work-group functions in <cache>/<xx>/<program>/<kernel>/<variant>: 0-0-0
# is the generic one, others (such as 64-1-1-goffs0-smallgrid) are compiled at a launch with
# that work-group size. Only generic ones may exist (none at all when the selftest ran on
# another OpenCL implementation).
if [ -d "$POCL_CACHE_DIR" ]; then
  generic=$(find "$POCL_CACHE_DIR" -mindepth 4 -maxdepth 4 -type d -name 0-0-0 | wc -l)
  specialised=$(find "$POCL_CACHE_DIR" -mindepth 4 -maxdepth 4 -type d ! -name 0-0-0)
  echo "PoCL work-group functions: $generic generic; specialised: ${specialised:-none}"
  if [ -n "$specialised" ]; then
    echo "PoCL compiled kernels again at their first launch"
    exit 1
  fi
fi
second=$(RAYONET_CACHE_DIR="$cache" "$rayonet" selftest 2>&1 >/dev/null)
echo "second run, stderr:"
echo "$second"
if grep -q "compil" <<<"$second"; then
  echo "the warm cache still compiled"
  exit 1
fi
