liod_add_test(test_drivers_xsens
  SOURCES test_xbus.cpp test_mtdata2_real.cpp test_mtdata2_roundtrip.cpp test_sample_stream.cpp
          test_session.cpp test_xbus_log.cpp test_device.cpp
  DEPS liod_drivers_xsens
  LABELS unit drivers)

liod_add_test(test_drivers_xsens_serial
  SOURCES test_serial_pty.cpp
  DEPS liod_drivers_xsens util Threads::Threads
  LABELS unit drivers serial)

# The libusb path under umockdev: one executable, run by ctest through umockdev-run (gtest
# discovery would run it outside the mock environment, where it skips).
find_program(LIOD_UMOCKDEV_RUN umockdev-run)
add_executable(test_drivers_xsens_usb test_usb_umockdev.cpp)
target_link_libraries(test_drivers_xsens_usb PRIVATE liod_drivers_xsens_usb GTest::gtest
                                                     GTest::gtest_main)
liod_configure_target(test_drivers_xsens_usb)
if(LIOD_UMOCKDEV_RUN)
  set(xsens_umockdev_dir ${CMAKE_CURRENT_SOURCE_DIR}/umockdev)
  # umockdev works by LD_PRELOAD: probed first (the mocked device must appear in its sysfs), the
  # test skipped loudly where the preload does not take.
  add_test(NAME xsens_usb_umockdev
           COMMAND ${PROJECT_SOURCE_DIR}/tests/run_if_works.sh umockdev
                   ${LIOD_UMOCKDEV_RUN} -d ${xsens_umockdev_dir}/mti.umockdev --
                   sh -c "ls /sys/bus/usb/devices | grep -q ."
                   --then
                   ${LIOD_UMOCKDEV_RUN} -d ${xsens_umockdev_dir}/mti.umockdev
                   -i /dev/bus/usb/001/002=${xsens_umockdev_dir}/mti.ioctl --
                   $<TARGET_FILE:test_drivers_xsens_usb>)
  set_tests_properties(xsens_usb_umockdev PROPERTIES LABELS "unit+drivers+usb" TIMEOUT 60
                       SKIP_RETURN_CODE 77)
else()
  message(STATUS "umockdev-run not found: the Xsens libusb test is not registered")
endif()

# Real removal and re-appearance of the device: the test drives a umockdev testbed itself
# (libumockdev) and runs under umockdev-wrapper.
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(LIOD_UMOCKDEV_WRAPPER umockdev-wrapper)
if(UMOCKDEV_FOUND AND LIOD_UMOCKDEV_WRAPPER)
  add_executable(test_drivers_xsens_usb_replug test_usb_replug.cpp)
  target_link_libraries(test_drivers_xsens_usb_replug PRIVATE liod_drivers_xsens_usb
                        PkgConfig::UMOCKDEV GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_drivers_xsens_usb_replug PRIVATE
                             XSENS_UMOCKDEV_DIR="${CMAKE_CURRENT_SOURCE_DIR}/umockdev")
  liod_configure_target(test_drivers_xsens_usb_replug)
  add_test(NAME xsens_usb_replug_umockdev
           COMMAND ${PROJECT_SOURCE_DIR}/tests/run_if_works.sh umockdev
                   ${LIOD_UMOCKDEV_RUN} -d ${xsens_umockdev_dir}/mti.umockdev --
                   sh -c "ls /sys/bus/usb/devices | grep -q ."
                   --then
                   ${LIOD_UMOCKDEV_WRAPPER} $<TARGET_FILE:test_drivers_xsens_usb_replug>)
  set_tests_properties(xsens_usb_replug_umockdev PROPERTIES LABELS "unit+drivers+usb" TIMEOUT 60
                       SKIP_RETURN_CODE 77)
endif()
