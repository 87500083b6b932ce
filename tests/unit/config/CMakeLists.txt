liod_add_test(test_config SOURCES test_config.cpp DEPS liod_config LABELS unit config)
liod_add_test(test_fastlio SOURCES test_fastlio.cpp DEPS liod_config LABELS unit config)
