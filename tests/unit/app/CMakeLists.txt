liod_add_test(test_unit_drop_in SOURCES test_unit_drop_in.cpp DEPS liod_app liod_config
              LABELS unit daemon)
target_include_directories(test_unit_drop_in PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
