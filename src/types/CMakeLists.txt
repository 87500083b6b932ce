# The vocabulary every module shares: stamps and clock names, points, scans, IMU samples, poses,
# the navigation state with its manifold operations. Depends on liod_math only, so that drivers,
# the publisher, the simulator and the file formats do not link the estimator (liod_core).
liod_add_library(liod_types
  SOURCES
    pose.cpp       # pose interpolation
    nav_state.cpp  # boxplus / boxminus and their Jacobians
  DEPS liod_math)
