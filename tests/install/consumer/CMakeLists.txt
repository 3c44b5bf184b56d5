# A tiny project that uses an installed sartor the way a downstream user would:
# find_package(sartor) from CMAKE_PREFIX_PATH and link sartor::modeling.
# Built by tests/install/run_install_test.sh against a fresh temporary install.
cmake_minimum_required(VERSION 3.25)
project(sartor_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(sartor 0.1 REQUIRED)

# The static libraries' private dependencies must come back as real targets
# through sartorConfig.cmake's find_dependency calls.
foreach(t sartor::modeling sartor::db sartor::surrogate Ceres::ceres OpenMeshCore draco::draco
          fmt::fmt nlohmann_json::nlohmann_json Eigen3::Eigen)
  if(NOT TARGET ${t})
    message(FATAL_ERROR "installed sartor package does not provide target ${t}")
  endif()
endforeach()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sartor::modeling)
