#!/usr/bin/env bash
# Builds every libFuzzer target of fuzz/ with clang (-fsanitize=fuzzer,address,undefined) against
# the decoder sources and runs each for a bounded time, starting from fuzz/corpus/<target>/.
# New interesting inputs go to a scratch corpus (the checked-in seeds stay as they are); a crash
# leaves its input in the scratch directory and makes the script exit non-zero.
#
#   fuzz/run.sh                 # 20 s per target
#   FUZZ_SECONDS=60 fuzz/run.sh piper_feedback
#   FUZZ_OUT=/tmp/fuzz fuzz/run.sh   # keep binaries/corpora/crashes there
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
seconds="${FUZZ_SECONDS:-20}"
out="${FUZZ_OUT:-$(mktemp -d /tmp/openmaster-fuzz.XXXXXX)}"
cxx="${FUZZ_CXX:-clang++}"
mkdir -p "$out"

declare -A sources=(
  [piper_feedback]="src/devices/piper_protocol.cpp src/devices/can_bus.cpp"
  [mf4005_reply]="src/devices/mf4005_protocol.cpp src/devices/can_bus.cpp"
  [grasp_line]="src/devices/grasp_serial_parser.cpp"
  [evdev]=""
)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=(piper_feedback mf4005_reply grasp_line evdev); fi

status=0
for t in "${targets[@]}"; do
  if [ -z "${sources[$t]+x}" ]; then echo "unknown fuzz target '$t'" >&2; exit 2; fi
  bin="$out/fuzz_$t"
  srcs=()
  for s in ${sources[$t]}; do srcs+=("$root/$s"); done
  echo "== building $t"
  "$cxx" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -I"$root/src" -I"$here" "$here/fuzz_$t.cpp" "${srcs[@]}" -o "$bin"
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
