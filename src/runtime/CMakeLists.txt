# Runtime pieces of the daemon's pipeline: lock-free SPSC rings, buffer recycling, the waiter.
liod_add_library(liod_runtime SOURCES notifier.cpp DEPS Threads::Threads)
