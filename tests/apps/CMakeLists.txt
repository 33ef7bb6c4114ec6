# End-to-end tests of the `openmaster` commands: they run the built executable.
# One executable of these tests: the built commands and the IDL-only helper programs they run.
function(openmaster_app_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE openmaster_test_support openmaster_analysis GTest::gtest
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE
    OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    OPENMASTER_BINARY_DIR="${CMAKE_BINARY_DIR}"
    OPENMASTER_EXE="$<TARGET_FILE:openmaster>"
    # The IDL-only second master-state writer (tests/link/second_source).
    OPENMASTER_SECOND_SOURCE="$<TARGET_FILE:second_master_source>"
    # The IDL-only subscriber (tests/interop).
    OPENMASTER_IDL_SUBSCRIBER="$<TARGET_FILE:interop_idl_subscriber>")
  add_dependencies(${name} openmaster second_master_source interop_idl_subscriber)
  openmaster_target_defaults(${name})
endfunction()

openmaster_app_test(test_apps sim_command_test.cpp sim_inject_test.cpp sim_ui_test.cpp
                    dds_session_test.cpp sides_ui_test.cpp sides_test.cpp
                    dds_second_source_test.cpp emulate_test.cpp envelope_test.cpp
                    endpoint_session_test.cpp)
# One at a time (RESOURCE_LOCK): these tests run whole sessions, several of them paced to the wall
# clock with two real-time processes over DDS, and compare figures that depend on the processes
# keeping their 1 kHz / 200 Hz slots. Two of them side by side on a 2-core machine measure each
# other (a DDS bench run beside the sides' DDS run shifted the fitted delay by one 5-ms console
# period). Tests of the other executables still run beside them. The lockstep suites (`sim`,
# `analyze`) stay under the lock too: run beside the sessions (Chromium, MuJoCo at full speed), a
# hardware console's start lost its emulated PiPER's feedback once (ConsoleHardware.ASignal…).
gtest_discover_tests(test_apps WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 RESOURCE_LOCK openmaster_sessions)

# Reference sets (reference import, analyze --reference FILE): lockstep `sim` and file work, no
# timing figures, so outside the sessions lock.
openmaster_app_test(test_apps_reference reference_command_test.cpp)
target_link_libraries(test_apps_reference PRIVATE openmaster::dataset)
gtest_discover_tests(test_apps_reference WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The console and calibration on the emulated hardware (`emulate --rig` on ptys and FIFOs, the
# commands on the wall clock at SCHED_FIFO) run alone (RUN_SERIAL): beside processes that keep the
# cores busy the emulated PiPER's feedback still missed its 25 ms watchdog in some runs (a CI run;
# reproduced with two busy loops), no real-time loop on either side late. What carries it outside
# those threads (the kernel's pty and loopback work, a time-shared DDS subscriber) waits behind
# the busy processes.
openmaster_app_test(test_apps_hardware console_hardware_test.cpp calibrate_hardware_test.cpp)
gtest_discover_tests(test_apps_hardware WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

# The two-host tests (NetnsLink.*, NetnsSession.*: two network namespaces joined by a veth pair,
# made and deleted by the test; root and iproute2) run alone (RUN_SERIAL): the session test
# compares a session's tracking across the pair with a loopback session's, and a hand held while
# streaming makes the two incomparable (a rerun only where a stall of the machine is proven,
# docs/testing.md). Beside two compile jobs, 2 of 20 sessions had a hand held by a ~100-ms stall
# (console, or console and follower), and once the console's stream stopped for 20 ms with the
# reference loops on time (real-time work beside the session at the processes' priorities).
# 35-45 s; up to about 100 s (sanitized) when stalls of the machine make sessions run again.
openmaster_app_test(test_apps_netns netns_session_test.cpp)
gtest_discover_tests(test_apps_netns WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
