# Bounded libFuzzer runs in CTest: one test per target of fuzz/run.sh (fuzz.<target>), each building
# its target with clang (-fsanitize=fuzzer,address,undefined) and fuzzing it for
# OPENMASTER_FUZZ_SECONDS from the checked-in seeds; a crash, leak, UB report or invariant
# violation fails the test and leaves the input under <build>/fuzz/<target>/crash_<target>/.
# The seeds themselves also replay in the regular test executables (fuzz/corpus_replay.hpp).
set(OPENMASTER_FUZZ_SECONDS 8 CACHE STRING "seconds each libFuzzer target runs under CTest (0: off)")
find_program(OPENMASTER_FUZZ_CLANG NAMES clang++ clang++-14)

if(OPENMASTER_FUZZ_SECONDS GREATER 0)
  execute_process(COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --list
                  OUTPUT_VARIABLE _fuzz_targets OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REPLACE "\n" ";" _fuzz_targets "${_fuzz_targets}")
  set(_fuzz_cxx "${OPENMASTER_FUZZ_CLANG}")
  if(CMAKE_CXX_COMPILER_LAUNCHER)
    set(_fuzz_cxx "${CMAKE_CXX_COMPILER_LAUNCHER} ${OPENMASTER_FUZZ_CLANG}")
  endif()
  foreach(target IN LISTS _fuzz_targets)
    if(OPENMASTER_FUZZ_CLANG)
      # At nice 19: a fuzz run keeps a CPU busy for its whole time (clang, then libFuzzer), and
      # the kernel's tty work (the kworkers that move bytes through the emulators' ptys, at
      # nice 0) shares a CPU with it; at equal nice a pty reply of a test beside it waited over
      # 50 ms with no real-time loop late (a drive watchdog trip in CalibrateHardware.*).
      add_test(NAME fuzz.${target}
               COMMAND nice -n 19 ${CMAKE_CURRENT_SOURCE_DIR}/run.sh
                       --seconds ${OPENMASTER_FUZZ_SECONDS} ${target}
               WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(fuzz.${target} PROPERTIES LABELS fuzz TIMEOUT 600
        ENVIRONMENT "FUZZ_OUT=${CMAKE_CURRENT_BINARY_DIR}/${target};FUZZ_CXX=${_fuzz_cxx}")
    else()
      # CI must fuzz: a missing clang is a failing test, not a silent skip.
      add_test(NAME fuzz.${target} COMMAND ${CMAKE_COMMAND} -E echo
               "clang++ not found: install clang and libclang-rt-14-dev (scripts/install-deps)")
      set_tests_properties(fuzz.${target} PROPERTIES LABELS fuzz WILL_FAIL TRUE)
    endif()
  endforeach()
endif()
