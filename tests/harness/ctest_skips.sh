#!/usr/bin/env bash
# Counts the tests a ctest run did not run, from its JUnit file (ctest --output-junit FILE):
# skipped (a GTEST_SKIP: gtest_discover_tests marks "[  SKIPPED ]" as a skip) and disabled ones.
# Prints the count and the names; exits 1 when CI=true and the count is not zero (in CI every
# test runs: a missing tool is a failure, never a skip — issue 19), 2 when FILE is unreadable.
#
#   tests/harness/ctest_skips.sh JUNIT.xml
set -euo pipefail

junit=${1:?usage: ctest_skips.sh JUNIT.xml}
if [ ! -r "$junit" ]; then
  echo "ctest_skips: no JUnit file $junit (did ctest run with --output-junit?)" >&2
  exit 2
fi
# One <testcase ...> element per test, status="run" | "fail" | "notrun" (skipped) | "disabled".
names=$(grep -o '<testcase [^>]*status="\(notrun\|disabled\)"' "$junit" |
  sed 's/.* name="\([^"]*\)".* status="\([a-z]*\)".*/\1 (\2)/' || true)
tests=$(grep -c '<testcase ' "$junit" || true)
count=0
[ -n "$names" ] && count=$(printf '%s\n' "$names" | wc -l)
echo "tests skipped or not run: $count of $tests"
if [ "$count" -gt 0 ]; then
  printf '%s\n' "$names" | sed 's/^/  /'
  if [ "${CI:-}" = "true" ]; then
    echo "CI=true: every test must run; a skip hides what it did not check" >&2
    exit 1
  fi
fi
exit 0
