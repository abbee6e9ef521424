#!/usr/bin/env bash
# ctest_lsan_retry.sh BUILD_DIR [CTEST_ARGS...]: runs the tests of BUILD_DIR once, without
# retries, then reruns (at most twice) only the failed tests whose output shows LeakSanitizer's
# exit-time tracer crash ("Tracer caught signal 11" and "LeakSanitizer has encountered a fatal
# error", with no failed gtest assertion; google/sanitizers#1353). Any other failure, on the
# first run or on a rerun, fails the script. Prints how many tests were rerun, and which.
set -euo pipefail
build=$1
shift
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The failed tests of a ctest JUnit file, one per line: "lsan NAME" when the output is the
# tracer crash alone, "other NAME" for any other failure.
classify() {
  python3 - "$1" <<'EOF'
import sys
import xml.etree.ElementTree as ET

for case in ET.parse(sys.argv[1]).getroot().iter("testcase"):
    if case.get("status") != "fail":
        continue
    out = case.findtext("system-out") or ""
    lsan = ("Tracer caught signal 11" in out and "LeakSanitizer has encountered a fatal error" in out
            and "[  FAILED  ]" not in out)
    print(("lsan " if lsan else "other ") + case.get("name"))
EOF
}

# run_ctest JUNIT [ARGS...]: ctest with the whole output of failed tests kept; a failure that
# the JUnit file does not show (no tests found, ctest's own error) fails the script.
run_ctest() {
  local junit=$1 rc=0
  shift
  ctest --test-dir "$build" --output-on-failure --test-output-size-failed 1048576 --output-junit "$junit" "$@" || rc=$?
  if [ "$rc" -ne 0 ] && ! classify "$junit" | grep -q .; then
    echo "ctest_lsan_retry: ctest failed (exit $rc) without a failed test" >&2
    exit 1
  fi
}

run_ctest "$work/run0.xml" "$@"
retried=()
for attempt in 0 1 2; do
  classify "$work/run$attempt.xml" > "$work/failed$attempt"
  if grep -q '^other ' "$work/failed$attempt"; then
    echo "ctest_lsan_retry: failed (not LeakSanitizer's tracer crash):" >&2
    sed -n 's/^other /  /p' "$work/failed$attempt" >&2
    exit 1
  fi
  mapfile -t crashed < <(sed -n 's/^lsan //p' "$work/failed$attempt")
  [ ${#crashed[@]} -eq 0 ] && break
  if [ "$attempt" -eq 2 ]; then
    echo "ctest_lsan_retry: LeakSanitizer's tracer crashed on every try of:" >&2
    printf '  %s\n' "${crashed[@]}" >&2
    exit 1
  fi
  for name in "${crashed[@]}"; do
    [[ " ${retried[*]-} " == *" $name "* ]] || retried+=("$name")
  done
  # The names as one anchored regular expression, metacharacters escaped.
  regex=$(printf '%s\n' "${crashed[@]}" | python3 -c \
    'import re, sys; print("^(" + "|".join(re.escape(l.rstrip("\n")) for l in sys.stdin) + ")$")')
  echo "ctest_lsan_retry: rerun $((attempt + 1)) of ${#crashed[@]} test(s) after LeakSanitizer's tracer crash"
  run_ctest "$work/run$((attempt + 1)).xml" -R "$regex"
done
echo "ctest_lsan_retry: ${#retried[@]} test(s) rerun after LeakSanitizer's tracer crash${retried[*]:+: ${retried[*]}}"
