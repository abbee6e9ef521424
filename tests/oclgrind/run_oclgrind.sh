#!/usr/bin/env bash
# Runs a command under Oclgrind (the OpenCL simulator) on its own platform, with its checks:
# data races, reads of uninitialised memory, OpenCL API misuse. Oclgrind reports a diagnostic
# without changing the exit status, so its log is collected and any line in it fails the run.
# usage: run_oclgrind.sh [--without-uninitialized] COMMAND [ARGS...]
# --without-uninitialized: Oclgrind 21.10's --uninitialized check aborts on LLVM's `freeze`
# instruction, which its compiler emits for some kernels; those run with the other checks.
set -u
checks=(--data-races --uninitialized --check-api)
if [ "${1:-}" = "--without-uninitialized" ]; then
  checks=(--data-races --check-api)
  shift
fi
command -v oclgrind > /dev/null || { echo "oclgrind is not installed (scripts/setup.sh installs it)" >&2; exit 1; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT
RAYONET_DEVICE=oclgrind oclgrind "${checks[@]}" --log "$log" "$@"
status=$?
if [ -s "$log" ]; then
  echo "Oclgrind diagnostics:" >&2
  head -c 20000 "$log" >&2
  exit 1
fi
exit "$status"
