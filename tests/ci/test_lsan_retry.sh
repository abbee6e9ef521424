#!/usr/bin/env bash
# .ci/ctest_lsan_retry.sh on small ctest projects whose tests fail on purpose: a test that
# shows LeakSanitizer's tracer crash once is rerun and the run passes; a test that fails once
# in three tries, a tracer crash on every try, and a crash after a failed assertion each fail it.
set -euo pipefail
script=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# behaviour.sh KIND COUNTER: counts its runs in COUNTER, then behaves as KIND on that run.
cat > "$work/behaviour.sh" <<'SH'
n=$(( $(cat "$2" 2>/dev/null || echo 0) + 1 ))
echo "$n" > "$2"
crash() { echo "[  PASSED  ] 1 test."; echo "Tracer caught signal 11: addr=0x0 pc=0x0 sp=0x0"
          echo "==1==LeakSanitizer has encountered a fatal error."; exit 1; }
case $1 in
  pass) echo "[  PASSED  ] 1 test." ;;
  crash_once) [ "$n" -eq 1 ] && crash; echo "[  PASSED  ] 1 test." ;;
  crash_always) crash ;;
  fail_once_in_three) [ $(( n % 3 )) -eq 1 ] && { echo "[  FAILED  ] 1 test."; exit 1; }; echo "[  PASSED  ] 1 test." ;;
  crash_after_failure) echo "[  FAILED  ] 1 test."; crash ;;
esac
SH

# project NAME KIND...: a ctest project with one test per KIND, named like a gtest case.
project() {
  local dir="$work/$1"
  shift
  mkdir -p "$dir"
  {
    echo "cmake_minimum_required(VERSION 3.16)"
    echo "project(demo NONE)"
    echo "enable_testing()"
    for kind in "$@"; do
      echo "add_test(NAME \"Suite/Case.${kind}/1x2_3\" COMMAND sh \"$work/behaviour.sh\" $kind \"$dir/$kind.count\")"
    done
  } > "$dir/CMakeLists.txt"
  cmake -S "$dir" -B "$dir/build" > /dev/null
  echo "$dir/build"
}

expect() {  # expect pass|fail PROJECT_BUILD: runs the script, checks its exit status
  local want=$1 build=$2 rc=0
  bash "$script" "$build" -j2 > "$build/out.txt" 2>&1 || rc=$?
  if { [ "$want" = pass ] && [ "$rc" -ne 0 ]; } || { [ "$want" = fail ] && [ "$rc" -eq 0 ]; }; then
    echo "FAIL: expected the script to $want on $build (exit $rc):"
    cat "$build/out.txt"
    exit 1
  fi
}

b=$(project once pass crash_once)
expect pass "$b"
grep -q "1 test(s) rerun after LeakSanitizer's tracer crash: Suite/Case.crash_once/1x2_3" "$b/out.txt"
[ "$(cat "$work/once/pass.count")" -eq 1 ]  # the passing test ran once: only crashed tests rerun

b=$(project flaky pass fail_once_in_three)
expect fail "$b"
grep -q "not LeakSanitizer's tracer crash" "$b/out.txt"

b=$(project always crash_always)
expect fail "$b"
[ "$(cat "$work/always/crash_always.count")" -eq 3 ]  # the first run and two reruns

b=$(project assertion crash_after_failure)
expect fail "$b"
[ "$(cat "$work/assertion/crash_after_failure.count")" -eq 1 ]  # not rerun

b=$(project clean pass)
expect pass "$b"
grep -q "0 test(s) rerun" "$b/out.txt"
echo "ctest_lsan_retry.sh: all scenarios behave"
