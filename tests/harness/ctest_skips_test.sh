#!/usr/bin/env bash
# A test of tests/harness/ctest_skips.sh (the skip count `make test` prints): on a JUnit file
# with one passed, one skipped (GTEST_SKIP), one failed and one disabled test it counts 2 not
# run, names them, passes without CI and fails with CI=true; on a file without skips it passes
# with CI=true and counts 0.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d /tmp/openmaster_skips_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }

cat >"$tmp/skips.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<testsuite name="x" tests="4" failures="1" disabled="1" skipped="1" hostname="" time="0">
	<testcase name="Suite.Passes" classname="Suite.Passes" time="0.01" status="run">
		<system-out></system-out>
	</testcase>
	<testcase name="Suite.Skips" classname="Suite.Skips" time="0.01" status="notrun">
		<skipped message="SKIP_REGULAR_EXPRESSION_MATCHED"/>
		<system-out>[  SKIPPED ] Suite.Skips</system-out>
	</testcase>
	<testcase name="Suite.Fails" classname="Suite.Fails" time="0.02" status="fail">
		<failure message=""/>
	</testcase>
	<testcase name="Suite.Off" classname="Suite.Off" time="0" status="disabled">
		<system-out>Disabled</system-out>
	</testcase>
</testsuite>
EOF
sed '/Suite.Skips/,/<\/testcase>/d;/Suite.Off/,/<\/testcase>/d' "$tmp/skips.xml" >"$tmp/clean.xml"

out=$(env -u CI "$here/ctest_skips.sh" "$tmp/skips.xml" 2>&1) || fail "without CI it failed: $out"
grep -q "tests skipped or not run: 2 of 4" <<<"$out" || fail "count: $out"
grep -q "Suite.Skips (notrun)" <<<"$out" || fail "skipped test not named: $out"
grep -q "Suite.Off (disabled)" <<<"$out" || fail "disabled test not named: $out"
if out=$(CI=true "$here/ctest_skips.sh" "$tmp/skips.xml" 2>&1); then
  fail "CI=true with a skip passed: $out"
fi
out=$(CI=true "$here/ctest_skips.sh" "$tmp/clean.xml" 2>&1) || fail "CI=true without skips failed: $out"
grep -q "tests skipped or not run: 0 of 2" <<<"$out" || fail "clean count: $out"
if "$here/ctest_skips.sh" "$tmp/none.xml" >/dev/null 2>&1; then fail "a missing file passed"; fi
[ "$status" -eq 0 ] && echo "ctest_skips.sh: counts, names, and fails CI on a skip"
exit $status
