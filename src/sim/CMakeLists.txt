# Simulator: scenes and ray casting, ground-truth motion, IMU and LiDAR models. No file I/O.
liod_add_library(liod_sim
  SOURCES
    scene.cpp scene_generator.cpp              # scenes, BVH ray casting
    scene_roads.cpp                            # tunnel and highway scenes
    world.cpp world_effects.cpp                # agents, foliage, rough ground, facade relief
    trajectory.cpp motion.cpp imu_model.cpp    # B-spline motion, procedural motions, IMU
    lidar_model.cpp scan_simulator.cpp         # LiDAR beam tables and sweep simulation
    simulation.cpp                             # a whole sequence: scene + motion + sensors
    recording_faults.cpp                       # packet loss, IMU dropouts and delay, extrinsic error
  DEPS liod_types)
