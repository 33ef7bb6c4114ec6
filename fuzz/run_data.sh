#!/usr/bin/env bash
# Builds the data-decoder libFuzzer targets of fuzz/ (MasterState codec, MCAP reader, config
# loader; harnesses in harness_<target>.hpp) with clang (-fsanitize=fuzzer,address,undefined)
# and runs each for a bounded time from fuzz/corpus/<target>/ — the same conventions as run.sh
# (scratch corpus and crash inputs under FUZZ_OUT, non-zero exit on a crash).
#
#   fuzz/run_data.sh                 # 20 s per target
#   FUZZ_SECONDS=60 fuzz/run_data.sh mcap
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
seconds="${FUZZ_SECONDS:-20}"
out="${FUZZ_OUT:-$(mktemp -d /tmp/openmaster-fuzz.XXXXXX)}"
cxx="${FUZZ_CXX:-clang++}"
mkdir -p "$out"

declare -A sources=(
  [master_state]="src/link/codec.cpp src/link/messages.cpp"
  [mcap]="src/record/mcap_reader.cpp src/record/crc32.cpp"
  [config]="src/core/config.cpp src/leader/config.cpp"
)
declare -A libs=(
  [master_state]=""
  [mcap]="-lzstd"
  [config]="-lyaml-cpp"
)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=(master_state mcap config); fi

status=0
for t in "${targets[@]}"; do
  if [ -z "${sources[$t]+x}" ]; then echo "unknown fuzz target '$t'" >&2; exit 2; fi
  bin="$out/fuzz_$t"
  srcs=()
  for s in ${sources[$t]}; do srcs+=("$root/$s"); done
  echo "== building $t"
  # shellcheck disable=SC2086
  "$cxx" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -I"$root/src" -I"$here" -isystem /usr/include/eigen3 "$here/fuzz_$t.cpp" "${srcs[@]}" \
    ${libs[$t]} -o "$bin"
  mkdir -p "$out/corpus_$t" "$out/crash_$t"
  echo "== running $t for ${seconds} s"
  if ! (cd "$out/crash_$t" && "$bin" -max_total_time="$seconds" -print_final_stats=1 \
        -artifact_prefix="$out/crash_$t/" "$out/corpus_$t" "$here/corpus/$t" \
        > "$out/$t.log" 2>&1); then
    echo "!! $t failed; see $out/$t.log and $out/crash_$t/" >&2
    tail -n 30 "$out/$t.log" >&2
    status=1
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$out/$t.log" | sed "s/^/   $t /" || true
  fi
done
echo "fuzz output in $out"
exit $status
