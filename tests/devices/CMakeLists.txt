# The console emulator's hardware check runs alone: it times each device's replies over ptys
# (SLCAN, serial, FIFOs), and beside the suite's busiest tests a reply came after the check's
# window (clean-clone CI: one MF4005 status reply of 23 late, once a PiPER firmware reply), as for
# the console and calibration tests on `emulate --rig` (tests/apps, test_apps_hardware).
openmaster_add_tests(devices GROUPED ConsoleEmulator.TheHardwareCheckPassesAgainstItOverSlcanPtysAndFifos)
if(TARGET test_devices)
  # the fuzz harnesses are shared with the corpus replay test
  target_include_directories(test_devices PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
  set_tests_properties(ConsoleEmulator.TheHardwareCheckPassesAgainstItOverSlcanPtysAndFifos
                       PROPERTIES RUN_SERIAL TRUE)
endif()
