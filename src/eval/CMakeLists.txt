# Trajectory evaluation (pure computation) and its plot (cairo).
liod_add_library(liod_eval SOURCES metrics.cpp streaming_summary.cpp DEPS liod_types)
liod_add_library(liod_plot SOURCES plot.cpp DEPS liod_eval PkgConfig::CAIRO)
