liod_add_test(test_scene SOURCES test_scene.cpp DEPS liod_sim LABELS unit sim)
liod_add_test(test_motion SOURCES test_trajectory.cpp test_imu_model.cpp DEPS liod_sim LABELS unit sim)
liod_add_test(test_lidar_sim SOURCES test_lidar_sim.cpp DEPS liod_sim LABELS unit sim)
liod_add_test(test_world SOURCES test_world.cpp DEPS liod_sim LABELS unit sim TIMEOUT 120)
liod_add_test(test_recording_faults SOURCES test_recording_faults.cpp DEPS liod_sim LABELS unit sim
              TIMEOUT 60)
liod_add_test(test_two_passes SOURCES test_two_passes.cpp DEPS liod_sim LABELS unit sim TIMEOUT 60)
