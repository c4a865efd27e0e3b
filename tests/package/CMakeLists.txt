# A separate CMake project that uses an installed capwatch: proves that find_package(capwatch)
# works and that capwatch::core and a dependency-free backend link with nothing but Eigen.
cmake_minimum_required(VERSION 3.22)
project(capwatch_consumer CXX)
find_package(capwatch REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE capwatch::core capwatch::backend_exact)
