#!/usr/bin/env bash
# A test of the test harness (issue 19): with each outside tool taken away in turn — Chromium,
# node, the npm packages of the tools folders, the built live page — every test that needs it
# must FAIL (not skip, not pass) with a message naming what is missing. The tools are taken away
# through what tests/support/test_tools.hpp honours, so nothing is moved or deleted and the tests
# running beside this one are not disturbed:
#   Chromium      CHROMIUM=<a path that does not exist>
#   node          PATH=<a directory of links to every program on PATH but node, npm, npx>
#   npm packages  OPENMASTER_TEST_JS_ROOT=<copies of the tools folders without node_modules>, the
#                 npm cache empty and offline (so the tests' own `npm ci` cannot install them)
#   the page      OPENMASTER_TEST_PAGE_DIR=<an empty directory>
# The checks come first in each test, so every run here takes a second or two.
#
#   missing_tools.sh TEST_LIVE TEST_APPS TEST_RECORD SOURCE_DIR
set -uo pipefail

test_live=${1:?usage: missing_tools.sh TEST_LIVE TEST_APPS TEST_RECORD SOURCE_DIR}
test_apps=${2:?}
test_record=${3:?}
src=${4:?}
tmp=$(mktemp -d /tmp/openmaster_harness_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
status=0

# The tests of each binary that need the browser, node and npm packages, the page.
live_chromium='LivePage.*'
apps_chromium='SimUi.PageEngages*:AnalyzeCommand.ReportRenders*'
live_node='LivePage.*:*LiveFoxgloveClient.*:LiveReplayCli.*'
apps_node='SimUi.PageEngages*:SidesUi.ConsoleAndFollower*:AnalyzeCommand.ReportRenders*'
record_node='McapCoreReader.*'
live_page='LivePage.*'
apps_page='SimUi.PageEngages*'

# expect WHAT NEEDLE BINARY FILTER [ENV...]: runs BINARY --gtest_filter=FILTER with ENV; every
# test that ran must have failed, the output must name NEEDLE once per test, nothing skipped.
expect() {
  local what=$1 needle=$2 bin=$3 filter=$4
  shift 4
  local log="$tmp/$(basename "$bin").$(echo "$what" | tr -c 'a-z0-9' _).log"
  env "$@" "$bin" --gtest_filter="$filter" --gtest_color=no >"$log" 2>&1
  local rc=$?
  local ran failed named skipped
  ran=$(grep -c '^\[ RUN      \]' "$log")
  failed=$(grep -c '^\[  FAILED  \] .* ([0-9]* ms)$' "$log")
  named=$(grep -cF -- "$needle" "$log")
  skipped=$(grep -c '^\[  SKIPPED \]' "$log")
  if [ "$rc" -ne 0 ] && [ "$ran" -gt 0 ] && [ "$failed" -eq "$ran" ] && [ "$named" -ge "$ran" ] &&
     [ "$skipped" -eq 0 ]; then
    echo "ok    without $what: $(basename "$bin") $filter — $ran of $ran failed naming it:"
    grep -F -m1 -- "$needle" "$log" | sed 's/^/        /'
  else
    echo "FAIL  without $what: $(basename "$bin") $filter — exit $rc, $ran ran, $failed failed," \
      "$named name \"$needle\", $skipped skipped; its output:"
    sed 's/^/        /' "$log"
    status=1
  fi
}

# 1. Chromium.
for pair in "$test_live|$live_chromium" "$test_apps|$apps_chromium"; do
  expect Chromium "missing test tool: Chromium" "${pair%%|*}" "${pair#*|}" \
    CHROMIUM="$tmp/no-such-dir/chromium"
done

# 2. node: a PATH that has every program of the current PATH except node, npm and npx.
mkdir -p "$tmp/bin"
IFS=: read -r -a path_dirs <<<"$PATH"
for d in "${path_dirs[@]}"; do
  [ -d "$d" ] && ln -s "$d"/* "$tmp/bin/" 2>/dev/null  # the first of a name on PATH wins
done
rm -f "$tmp/bin/node" "$tmp/bin/nodejs" "$tmp/bin/npm" "$tmp/bin/npx" "$tmp/bin/corepack"
if PATH="$tmp/bin" command -v node >/dev/null 2>&1; then
  echo "FAIL  could not build a PATH without node"
  status=1
fi
for pair in "$test_live|$live_node" "$test_apps|$apps_node" "$test_record|$record_node"; do
  expect node "missing test tool: node" "${pair%%|*}" "${pair#*|}" PATH="$tmp/bin"
done

# 3. The npm packages: the tools folders without node_modules, npm unable to fetch them.
for dir in tests/live/live_js tests/analysis/js tests/record/js; do
  mkdir -p "$tmp/js/$dir"
  find "$src/$dir" -maxdepth 1 -type f \( -name '*.json' -o -name '*.mjs' \) \
    -exec cp {} "$tmp/js/$dir/" \;
done
mkdir -p "$tmp/npm-cache"
for pair in "$test_live|$live_node" "$test_apps|$apps_node" "$test_record|$record_node"; do
  expect "npm packages" "missing test tool: the npm packages" "${pair%%|*}" "${pair#*|}" \
    OPENMASTER_TEST_JS_ROOT="$tmp/js" npm_config_cache="$tmp/npm-cache" npm_config_offline=true \
    npm_config_update_notifier=false
done

# 4. The built page.
mkdir -p "$tmp/no-page"
for pair in "$test_live|$live_page" "$test_apps|$apps_page"; do
  expect "the built page" "missing test tool: the built live page" "${pair%%|*}" "${pair#*|}" \
    OPENMASTER_TEST_PAGE_DIR="$tmp/no-page"
done

exit $status
