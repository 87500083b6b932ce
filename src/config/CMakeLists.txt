# Configuration: the key registry (schema), YAML loading with validation, --set overrides,
# printing the effective configuration. yaml-cpp stays private to this module.
liod_add_library(liod_config
  SOURCES
    registry.cpp        # ConfigRegistry, value formatting and validation
    odometry_keys.cpp   # the estimator's keys (OdometryConfig)
    app_keys.cpp        # lidar, imu, publish and runtime keys (app_config.hpp)
    loader.cpp          # YAML -> LiodConfig, --set overrides, constraints
    printer.cpp         # LiodConfig -> commented YAML, documentation check
    fastlio.cpp         # FAST-LIO2 configuration files -> LiodConfig, with warnings
    import.cpp          # a loaded configuration -> the liod file liod-config import writes
  DEPS liod_core
  PRIVATE_DEPS ${LIOD_YAML_CPP_TARGET})
