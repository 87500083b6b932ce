liod_add_test(test_bag_nebula_real SOURCES test_bag_nebula_real.cpp
              DEPS liod_bag liod_drivers_io ${LIOD_YAML_CPP_TARGET} LABELS unit bag TIMEOUT 60)
liod_add_test(test_bag_roundtrip SOURCES test_bag_roundtrip.cpp DEPS liod_bag LABELS unit bag
              TIMEOUT 60)
