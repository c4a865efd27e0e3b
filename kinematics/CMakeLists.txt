# capwatch::kinematics: DH and URDF chains, robot models, capsule chains, cells, candidate pairs and
# radius fitting. urdfdom and assimp stay private: no public header includes them.
find_package(urdfdom REQUIRED)
find_package(assimp REQUIRED)

add_library(capwatch_kinematics
  src/candidates.cpp
  src/cell.cpp
  src/cell_generator.cpp
  src/config_batch.cpp
  src/dh.cpp
  src/radius_fit.cpp
  src/robot_model.cpp
  src/serial_chain.cpp
  src/sin_cos.cpp
  src/urdf.cpp
)
add_library(capwatch::kinematics ALIAS capwatch_kinematics)
set_target_properties(capwatch_kinematics PROPERTIES EXPORT_NAME kinematics)
target_include_directories(capwatch_kinematics PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(capwatch_kinematics PUBLIC capwatch::core
  PRIVATE urdfdom::urdfdom_model assimp::assimp)
capwatch_target_defaults(capwatch_kinematics)
# sin_cos.cpp is compiled once per x86-64 level (cpu_clones.hpp): with nothing fused and no errno or
# trap semantics in its way, every clone vectorises its loop and rounds alike.
set_source_files_properties(src/sin_cos.cpp PROPERTIES COMPILE_OPTIONS
  "-ffp-contract=off;-fno-math-errno;-fno-trapping-math")
# cell.cpp's fast walk rounds every product it writes out as written whatever -march a build adds,
# so that robots walked two by two, alone and in the robot lanes (config_lanes.cpp, also unfused)
# agree. (The constructor's Eigen products, which fold the fixed transforms once, may still fuse
# through Eigen's intrinsics; every walk reads the same folded values.)
set_source_files_properties(src/cell.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(CAPWATCH_WITH_SIMD)
  # The configuration batch's lane kernel: config_lanes.cpp compiles config_lanes-inl.h once per
  # x86 target (as the exact kernel) and re-includes itself by name, so its folder is on the
  # include path. No compiler-fused a*b+c beyond the kernel's explicit MulAdd (as the exact kernel).
  target_sources(capwatch_kinematics PRIVATE src/config_lanes.cpp)
  target_include_directories(capwatch_kinematics PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  set_source_files_properties(src/config_lanes.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
  capwatch_link_highway(capwatch_kinematics)
else()
  target_sources(capwatch_kinematics PRIVATE src/config_lanes_portable.cpp)
endif()
