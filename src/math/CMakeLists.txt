liod_add_library(liod_math SOURCES so3.cpp s2.cpp DEPS Eigen3::Eigen)
