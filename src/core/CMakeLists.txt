liod_add_library(liod_core SOURCES pose.cpp DEPS liod_math)
