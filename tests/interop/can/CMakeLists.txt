# SocketCAN for real: a QEMU guest (Debian kernel, busybox initramfs built by tools/can-guest)
# runs the statically linked probe against vcan0; the host test reads its verdict from the
# serial console. Label `can` (and `interop`).
set(can_sources
  ${PROJECT_SOURCE_DIR}/drivers/can/can_frame.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/j1939.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/xsens_can.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/imu_assembler.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/imu_encoder.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/candump.cpp
  ${PROJECT_SOURCE_DIR}/drivers/can/socketcan.cpp)

# The same sources compiled into one static program (no gtest inside the guest). Sanitizers do
# not link statically, so the probe keeps the project's warnings only when one is selected.
add_executable(liod_can_guest_probe can_guest_probe.cpp ${can_sources})
target_include_directories(liod_can_guest_probe PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(liod_can_guest_probe PRIVATE Eigen3::Eigen Threads::Threads)
target_link_options(liod_can_guest_probe PRIVATE -static)
if(LIOD_SANITIZER STREQUAL "")
  liod_configure_target(liod_can_guest_probe)
else()
  target_compile_options(liod_can_guest_probe PRIVATE -Wall -Wextra)
endif()

# Guest image: tools/can-guest fetches the kernel package from the Debian archive (cached, see
# the script) and packs the initramfs. --soft-fail keeps an unreachable archive from breaking the
# build; the test then fails and prints why.
set(guest_dir ${CMAKE_CURRENT_BINARY_DIR}/guest)
set(can_guest_script ${PROJECT_SOURCE_DIR}/tools/can-guest)
add_custom_command(
  OUTPUT ${guest_dir}/initrd.cpio.gz
  COMMAND ${can_guest_script} build --binary $<TARGET_FILE:liod_can_guest_probe>
          --out ${guest_dir} --soft-fail
  DEPENDS liod_can_guest_probe ${can_guest_script}
  COMMENT "CAN guest: Debian kernel + busybox initramfs around liod_can_guest_probe"
  VERBATIM)
add_custom_target(liod_can_guest_image ALL DEPENDS ${guest_dir}/initrd.cpio.gz)

# Whether this host's KVM runs a guest at all (a /dev/kvm can open and still not: no nested
# virtualisation); tools/can-guest asks it before it tries -accel kvm.
add_executable(liod_kvm_probe kvm_probe.cpp)
liod_configure_target(liod_kvm_probe)

# Worst case: a KVM trial that hangs (10 s) and then the TCG boot (~5 s, bounded at 60 s).
add_test(NAME interop_can_guest COMMAND ${can_guest_script} run --dir ${guest_dir}
                                        --kvm-probe $<TARGET_FILE:liod_kvm_probe>)
set_tests_properties(interop_can_guest PROPERTIES LABELS "interop;can" TIMEOUT 120)
# The fallback itself: a KVM trial far too short to boot must end in a TCG boot that passes
# (on a host whose KVM is unusable the probe already picks TCG; the test passes either way and
# its output says which path ran).
add_test(NAME interop_can_guest_kvm_fallback
         COMMAND ${CMAKE_COMMAND} -E env LIOD_CAN_GUEST_KVM_TRIAL=0.05
                 ${can_guest_script} run --dir ${guest_dir}
                 --kvm-probe $<TARGET_FILE:liod_kvm_probe>)
set_tests_properties(interop_can_guest_kvm_fallback PROPERTIES LABELS "interop;can" TIMEOUT 120
                     PASS_REGULAR_EXPRESSION "guest ran [0-9.]+ s under tcg"
                     RESOURCE_LOCK can_guest_console)
set_tests_properties(interop_can_guest PROPERTIES RESOURCE_LOCK can_guest_console)
# The probe refuses what is not a working KVM, with the step that failed.
set(kvm_refusal ${CMAKE_CURRENT_SOURCE_DIR}/expect_kvm_refusal.sh)
add_test(NAME interop_kvm_probe_refuses_a_non_kvm_device
         COMMAND ${kvm_refusal} $<TARGET_FILE:liod_kvm_probe> /dev/null
                 "unusable: KVM_GET_API_VERSION")
add_test(NAME interop_kvm_probe_refuses_a_missing_device
         COMMAND ${kvm_refusal} $<TARGET_FILE:liod_kvm_probe> /nonexistent/kvm "unusable: open")
set_tests_properties(interop_kvm_probe_refuses_a_non_kvm_device
                     interop_kvm_probe_refuses_a_missing_device PROPERTIES LABELS "interop;can"
                     TIMEOUT 30)
