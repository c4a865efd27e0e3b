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
