#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (-fsanitize=fuzzer,address,undefined) against
# the decoder sources they exercise and runs each for a bounded time, starting from the checked-in
# seeds in fuzz/corpus/<target>/. New interesting inputs go to a scratch corpus (the seeds stay as
# they are); a crash, leak, UB report or invariant violation leaves its input in the scratch
# directory and makes the script exit non-zero. CI runs every target through CTest (fuzz/CMakeLists.txt).
#
#   fuzz/run.sh                               # every target, 20 s each
#   fuzz/run.sh --seconds 60 piper_feedback   # one target
#   fuzz/run.sh --list                        # target names
#   FUZZ_OUT=/tmp/fuzz fuzz/run.sh            # keep objects/binaries/corpora/crashes there
#                                             # (else a scratch dir, removed when all pass)
#   FUZZ_CXX="ccache clang++" fuzz/run.sh     # compiler (objects are built one per command, so
#                                             # ccache can cache them)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
seconds="${FUZZ_SECONDS:-20}"
out="${FUZZ_OUT:-}"
read -r -a cxx <<<"${FUZZ_CXX:-clang++}"

# target → sources it links (besides fuzz_<target>.cpp) and libraries. Harnesses:
# fuzz_harness.hpp (device decoders), harness_<target>.hpp (data decoders).
declare -A sources=(
  [master_state]="src/link/codec.cpp src/link/messages.cpp"
  [piper_feedback]="src/devices/piper_protocol.cpp src/devices/can_bus.cpp"
  [mf4005_reply]="src/devices/mf4005_protocol.cpp src/devices/can_bus.cpp"
  [can_error_frame]="src/devices/can_socket.cpp src/devices/can_bus.cpp"
  [grasp_line]="src/devices/grasp_serial_parser.cpp"
  [slcan_line]="src/devices/can_slcan.cpp src/devices/can_bus.cpp src/core/realtime.cpp"
  [evdev]=""
  [mcap]="src/record/mcap_reader.cpp src/record/crc32.cpp"
  [config]="src/core/config.cpp src/leader/config.cpp"
  [parquet]="@thrift src/dataset/parquet.cpp src/dataset/parquet_reader.cpp src/dataset/parquet_encoding.cpp"
)
declare -A libs=([mcap]="-lzstd" [config]="-lyaml-cpp" [parquet]="-lthrift -lsnappy -lz -lzstd")
all=(master_state piper_feedback mf4005_reply can_error_frame grasp_line slcan_line evdev mcap config
     parquet)

targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --list) printf '%s\n' "${all[@]}"; exit 0 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    -*) echo "fuzz/run.sh: unknown option '$1'" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")
own_out=0  # a scratch directory of this run: removed when every target passed
if [ -z "$out" ]; then out="$(mktemp -d /tmp/openmaster-fuzz.XXXXXX)"; own_out=1; fi
mkdir -p "$out/obj"

flags=(-std=c++20 -O1 -gline-tables-only -fno-omit-frame-pointer -fno-sanitize-recover=undefined
       -I"$root/src" -I"$here" -isystem /usr/include/eigen3 -isystem "$out/thrift")

# compile SOURCE → object under $out/obj (one compiler call per file, so ccache can cache it).
# @thrift: the Parquet metadata structures, generated from src/dataset/parquet.thrift.
compile() {
  local src="$root/$1" obj="$out/obj/${1//\//_}.o"
  if [ "$1" = "@thrift" ]; then
    mkdir -p "$out/thrift"
    thrift --gen cpp:no_skeleton -out "$out/thrift" "$root/src/dataset/parquet.thrift"
    src="$out/thrift/parquet_types.cpp" obj="$out/obj/parquet_types.o"
  fi
  "${cxx[@]}" "${flags[@]}" -fsanitize=fuzzer-no-link,address,undefined -c "$src" -o "$obj"
  echo "$obj"
}

status=0
for t in "${targets[@]}"; do
  if [ -z "${sources[$t]+x}" ]; then echo "fuzz/run.sh: unknown target '$t' (--list)" >&2; exit 2; fi
  bin="$out/fuzz_$t"
  objs=("$(compile "fuzz/fuzz_$t.cpp")")
  for s in ${sources[$t]}; do objs+=("$(compile "$s")"); done
  # shellcheck disable=SC2086
  "${cxx[@]}" "${flags[@]}" -fsanitize=fuzzer,address,undefined "${objs[@]}" ${libs[$t]:-} -o "$bin"
  rm -rf "$out/crash_$t"
  mkdir -p "$out/corpus_$t" "$out/crash_$t"
  echo "== $t: ${seconds} s from $(find "$here/corpus/$t" -type f | wc -l) seeds"
  if ! (cd "$out/crash_$t" && "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$out/crash_$t/" "$out/corpus_$t" "$here/corpus/$t" \
        > "$out/$t.log" 2>&1) || [ -n "$(ls -A "$out/crash_$t")" ]; then
    echo "!! $t failed; log $out/$t.log, inputs in $out/crash_$t/" >&2
    tail -n 40 "$out/$t.log" >&2
    status=1
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$out/$t.log" | sed "s/^/   $t /" || true
    echo "   $t corpus now $(find "$out/corpus_$t" -type f | wc -l) scratch inputs"
  fi
done
if [ "$own_out" -eq 1 ] && [ "$status" -eq 0 ]; then
  rm -rf "$out"  # nothing to look at: no crash; FUZZ_OUT=DIR keeps a run's output
else
  echo "fuzz output in $out"
fi
exit $status
