#!/bin/sh
# Run each GoogleTest binary given after the build directory, show its output, and end with
# one plain line `N passed, N failed, N skipped` over all of them. Exits non-zero on any
# failure, including a binary that crashed or printed no summary (counted as one failure).
set -u
build=$1; shift
mkdir -p "$build/test-logs"
passed=0; failed=0; skipped=0; bad=0

for bin in "$@"; do
  name=$(basename "$bin")
  log="$build/test-logs/$name.log"
  echo "=== $name"
  "$bin" --gtest_color=no >"$log" 2>&1
  rc=$?
  # Show failures and skips in full, the rest as the summary.
  grep -E '^\[  (FAILED|SKIPPED) |Failure|error:|^\[==========\]|^\[  PASSED  \]' "$log" | sed 's/^/  /'
  p=$(grep -c '^\[       OK \]' "$log")
  f=$(grep -cE '^\[  FAILED  \] .* \([0-9]+ ms\)$' "$log")
  s=$(grep -cE '^\[  SKIPPED \] .* \([0-9]+ ms\)$' "$log")
  if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
    echo "  $name exited with status $rc without a failed test (crash?); last lines of $log:"
    tail -n 20 "$log" | sed 's/^/  | /'
    f=1
  fi
  if ! grep -q '^\[==========\] .* ran\.' "$log" && [ "$rc" -eq 0 ]; then
    echo "  $name printed no GoogleTest summary"; f=$((f + 1))
  fi
  [ "$f" -gt 0 ] && bad=1
  passed=$((passed + p)); failed=$((failed + f)); skipped=$((skipped + s))
done

echo "$passed passed, $failed failed, $skipped skipped"
[ "$bad" -eq 0 ]
