liod_add_test(test_so3 SOURCES test_so3.cpp DEPS liod_math LABELS unit math)
liod_add_test(test_s2 SOURCES test_s2.cpp DEPS liod_math LABELS unit math)
liod_add_test(test_numeric_diff SOURCES test_numeric_diff.cpp DEPS liod_math LABELS unit math)
