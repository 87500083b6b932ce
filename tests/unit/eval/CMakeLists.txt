liod_add_test(test_eval SOURCES test_metrics.cpp test_plot.cpp DEPS liod_eval liod_plot
              LABELS unit eval)
# Replaces the global allocation functions (alloc_counter.hpp): its own executable.
liod_add_test(test_streaming_summary SOURCES test_streaming_summary.cpp DEPS liod_eval
              LABELS unit eval)

# Runs the liod-eval binary on files it writes to a temporary directory.
liod_add_test(test_liod_eval_tool SOURCES test_liod_eval_tool.cpp
              DEPS liod_dataset nlohmann_json::nlohmann_json LABELS unit eval tools)
target_compile_definitions(test_liod_eval_tool PRIVATE LIOD_EVAL_BINARY="$<TARGET_FILE:liod-eval>")
add_dependencies(test_liod_eval_tool liod-eval)
