liod_add_test(test_so3 SOURCES test_so3.cpp DEPS liod_math LABELS unit math)
