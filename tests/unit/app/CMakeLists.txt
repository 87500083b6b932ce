liod_add_test(test_unit_drop_in SOURCES test_unit_drop_in.cpp DEPS liod_app liod_config
              LABELS unit daemon)
target_include_directories(test_unit_drop_in PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
liod_add_test(test_diagnostics SOURCES test_diagnostics.cpp DEPS liod_app LABELS unit daemon
              TIMEOUT 30)
target_include_directories(test_diagnostics PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
