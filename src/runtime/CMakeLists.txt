# Runtime pieces of the daemon's pipeline: lock-free SPSC rings, buffer recycling, the waiter, and
# the threads the estimator core does not own (ThreadExecutor; the core's executor.hpp is
# header-only, so no link to liod_core).
liod_add_library(liod_runtime SOURCES notifier.cpp thread_executor.cpp DEPS Threads::Threads)
