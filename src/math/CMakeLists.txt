liod_add_library(liod_math SOURCES so3.cpp DEPS Eigen3::Eigen)
