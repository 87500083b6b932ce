# The tests use liod/types/scan.hpp (plain structs, header-only; same include root as liod_runtime).
liod_add_test(test_spsc_ring SOURCES test_spsc_ring.cpp DEPS liod_runtime LABELS unit runtime)
liod_add_test(test_notifier SOURCES test_notifier.cpp DEPS liod_runtime LABELS unit runtime)
liod_add_test(test_recycling_channel SOURCES test_recycling_channel.cpp DEPS liod_runtime
              LABELS unit runtime)
liod_add_test(test_runtime_alloc SOURCES test_runtime_alloc.cpp DEPS liod_runtime liod_core
              LABELS unit runtime)
# liod::Executor (core, header-only) on the caller's thread and on runtime::ThreadExecutor's.
liod_add_test(test_executor SOURCES test_executor.cpp DEPS liod_runtime LABELS unit runtime)
liod_add_test(test_latency_histogram SOURCES test_latency_histogram.cpp DEPS liod_runtime
              LABELS unit runtime)
liod_add_test(test_failure_episodes SOURCES test_failure_episodes.cpp DEPS liod_runtime
              LABELS unit runtime)
