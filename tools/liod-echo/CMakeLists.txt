# In the daemon package: it is how a user on the robot sees the pose.
liod_add_tool(liod-echo SOURCES main.cpp DEPS liod_publish liod_dataset COMPONENT daemon)
target_link_libraries(liod-echo PRIVATE liod_setup)
