cmake_minimum_required(VERSION 3.16)
# C is enabled because Debian's VTK (pulled in by PCL's CMake config) refers to MPI::MPI_C.
project(leaf_probe C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(LEAF_PROBE_WERROR "Treat warnings in leaf_probe's own code as errors" ON)
set(LEAF_PROBE_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter)
if(LEAF_PROBE_WERROR)
  list(APPEND LEAF_PROBE_WARNINGS -Werror)
endif()

set(ROS_COMPONENTS roscpp roslib std_msgs std_srvs geometry_msgs sensor_msgs visualization_msgs trajectory_msgs
                   actionlib actionlib_msgs diagnostic_msgs diagnostic_updater message_filters rosgraph_msgs tf2 tf2_ros
                   tf2_eigen urdf pcl_conversions)
find_package(catkin REQUIRED COMPONENTS ${ROS_COMPONENTS} message_generation)

find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Boost REQUIRED COMPONENTS program_options)
find_package(Threads REQUIRED)
find_package(MPI COMPONENTS C)
find_package(PCL REQUIRED COMPONENTS common io kdtree search features filters segmentation sample_consensus octree)
find_package(ZLIB REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(octomap REQUIRED)
find_package(embree 3 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_message_files(DIRECTORY msg)
add_service_files(DIRECTORY srv)
# The simulation's messages and services (msg/sim/, srv/sim/; every type named Sim*): one message namespace per
# package, so their headers are leaf_probe/Sim*.h; product code includes none (scripts/checks/layers,
# docs/architecture.md section 4).
add_message_files(DIRECTORY msg/sim)
add_service_files(DIRECTORY srv/sim)
add_action_files(DIRECTORY action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs trajectory_msgs actionlib_msgs)

# Core areas (folders src/<area>/), one library each (see below); listed here for catkin's exports. The product
# areas run on the lab PC; the simulation areas (the simulated world, the fake UR controller) only in simulation and
# tests. No product library, node or tool links a simulation area (scripts/checks/layers; docs/architecture.md).
set(PRODUCT_AREAS common geometry robot planning perception probing calibration driver study)
set(SIM_AREAS sim fake_ur)
set(CORE_AREAS ${PRODUCT_AREAS} ${SIM_AREAS})
set(LEAF_PROBE_AREA_LIBRARIES)
foreach(area ${CORE_AREAS})
  file(GLOB area_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${area}/*.cpp)
  if(area_sources)
    list(APPEND LEAF_PROBE_AREA_LIBRARIES leaf_probe_${area})
  endif()
endforeach()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES ${LEAF_PROBE_AREA_LIBRARIES} leaf_probe_ros leaf_probe_ros_sim
  CATKIN_DEPENDS ${ROS_COMPONENTS} message_runtime)

# Third-party headers come through imported targets, whose include directories are SYSTEM, so that -Werror
# applies to our code only. catkin's are added as SYSTEM directories for the same reason.
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})

# ---------------------------------------------------------------------------------------------------------------
# Core libraries, free of roscpp and of message headers (checked by scripts/checks/core_purity): one shared
# library leaf_probe_<area> per folder src/<area>/, each linking only its own dependencies (LEAF_PROBE_DEPS_<area>:
# other areas and third-party targets). A new area is one word in CORE_AREAS (plus its deps line; an area
# without one links leaf_probe_common only). leaf_probe_core is the umbrella target that links all of them.
# PCL is linked by component target (pcl_common, ...): ${PCL_LIBRARIES} would add VTK and Qt to every user.
# Perception instantiates PCL's algorithm templates itself (PCL_NO_PRECOMPILE) and links PCL's small core only.
set(LEAF_PROBE_PCL_CORE pcl_common pcl_kdtree pcl_search pcl_octree FLANN::FLANN)
set(LEAF_PROBE_DEPS_common Eigen3::Eigen yaml-cpp Threads::Threads nlohmann_json::nlohmann_json)
set(LEAF_PROBE_DEPS_geometry leaf_probe_common)
set(LEAF_PROBE_DEPS_robot leaf_probe_common leaf_probe_geometry ${urdfdom_LIBRARIES})
set(LEAF_PROBE_DEPS_planning leaf_probe_common leaf_probe_geometry leaf_probe_robot FLANN::FLANN)
set(LEAF_PROBE_DEPS_perception leaf_probe_common leaf_probe_geometry ${LEAF_PROBE_PCL_CORE} opencv_core ZLIB::ZLIB
                               octomap)
set(LEAF_PROBE_DEPS_probing leaf_probe_common leaf_probe_perception leaf_probe_planning leaf_probe_robot
                            leaf_probe_calibration leaf_probe_study pcl_io)
set(LEAF_PROBE_DEPS_calibration leaf_probe_common leaf_probe_robot leaf_probe_planning opencv_core opencv_imgproc opencv_imgcodecs
                                opencv_calib3d)
set(LEAF_PROBE_DEPS_sim leaf_probe_common leaf_probe_perception leaf_probe_planning leaf_probe_probing
                        leaf_probe_robot leaf_probe_calibration embree opencv_core opencv_imgproc opencv_imgcodecs
                        opencv_calib3d pcl_io)
set(LEAF_PROBE_DEPS_driver leaf_probe_common leaf_probe_robot Threads::Threads)
set(LEAF_PROBE_DEPS_fake_ur leaf_probe_common leaf_probe_robot Threads::Threads)
set(LEAF_PROBE_DEPS_study leaf_probe_common SQLite::SQLite3)
foreach(area ${CORE_AREAS})
  file(GLOB area_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${area}/*.cpp)
  if(NOT area_sources)
    continue()
  endif()
  set(lib leaf_probe_${area})
  add_library(${lib} SHARED ${area_sources})
  target_include_directories(${lib} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_compile_options(${lib} PRIVATE ${LEAF_PROBE_WARNINGS})
  # Every dependency must be declared: an undefined symbol fails the library's own link.
  target_link_options(${lib} PRIVATE LINKER:--no-undefined LINKER:--as-needed)
  if(DEFINED LEAF_PROBE_DEPS_${area})
    target_link_libraries(${lib} PUBLIC ${LEAF_PROBE_DEPS_${area}})
  else()
    target_link_libraries(${lib} PUBLIC leaf_probe_common)
  endif()
endforeach()
# Umbrella targets: leaf_probe_product (the product areas), leaf_probe_core (all areas, tests and sim tools).
set(LEAF_PROBE_PRODUCT_LIBRARIES ${PRODUCT_AREAS})
list(TRANSFORM LEAF_PROBE_PRODUCT_LIBRARIES PREPEND leaf_probe_)
add_library(leaf_probe_product INTERFACE)
target_link_libraries(leaf_probe_product INTERFACE ${LEAF_PROBE_PRODUCT_LIBRARIES})
add_library(leaf_probe_core INTERFACE)
target_link_libraries(leaf_probe_core INTERFACE ${LEAF_PROBE_AREA_LIBRARIES})
# The source folder is compiled into one translation unit only (common/package_paths.cpp), so that every other
# object file is the same in any checkout and ccache shares it.
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/common/package_paths.cpp PROPERTIES COMPILE_DEFINITIONS
                            LEAF_PROBE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# ---------------------------------------------------------------------------------------------------------------
# leaf_probe_ros (src/ros/): the product's nodes, message conversions and parameter loading, over the product areas.
# leaf_probe_ros_sim (src/ros/sim/): the simulation's nodes (sim sensors, world, auditor, instrument, fake UR
# controller, sim_coordinator, sim_calibration_routine, sim_accuracy_runner), over leaf_probe_ros and the simulation
# areas.
file(GLOB ROS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ros/*.cpp)
add_library(leaf_probe_ros SHARED ${ROS_SOURCES})
target_compile_options(leaf_probe_ros PRIVATE ${LEAF_PROBE_WARNINGS})
target_link_options(leaf_probe_ros PRIVATE LINKER:--no-undefined LINKER:--as-needed)
target_link_libraries(leaf_probe_ros PUBLIC leaf_probe_product ${catkin_LIBRARIES})
add_dependencies(leaf_probe_ros ${PROJECT_NAME}_generate_messages_cpp)
file(GLOB ROS_SIM_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ros/sim/*.cpp)
add_library(leaf_probe_ros_sim SHARED ${ROS_SIM_SOURCES})
target_compile_options(leaf_probe_ros_sim PRIVATE ${LEAF_PROBE_WARNINGS})
target_link_options(leaf_probe_ros_sim PRIVATE LINKER:--no-undefined LINKER:--as-needed)
target_link_libraries(leaf_probe_ros_sim PUBLIC leaf_probe_ros leaf_probe_sim leaf_probe_fake_ur)

# One executable per node: src/nodes/<name>_node.cpp -> <name>. A node whose name is in LEAF_PROBE_SIM_NODES is
# the simulation's (leaf_probe_ros_sim); every other one is the product's and links leaf_probe_ros only.
set(LEAF_PROBE_SIM_NODES fake_ur_controller sim_accuracy_runner sim_auditor sim_calibration_routine sim_coordinator
                         sim_instrument sim_kinect sim_profilometer sim_world)
file(GLOB NODE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/nodes/*_node.cpp)
foreach(source ${NODE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  string(REGEX REPLACE "_node$" "" name ${name})
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
  target_link_options(${name} PRIVATE LINKER:--as-needed)
  if(name IN_LIST LEAF_PROBE_SIM_NODES)
    target_link_libraries(${name} leaf_probe_ros_sim)
  else()
    target_link_libraries(${name} leaf_probe_ros)
  endif()
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endforeach()

# Command-line tools: src/tools/<name>.cpp -> <name> (ROS-free). The simulation's tools (LEAF_PROBE_SIM_TOOLS)
# link every area; the others the product areas only, or the areas LEAF_PROBE_TOOL_AREAS_<name> lists.
set(LEAF_PROBE_SIM_TOOLS accuracy_test calibrate_sim probe_job sim_scene)
set(LEAF_PROBE_TOOL_AREAS_segment_leaves common perception)
set(LEAF_PROBE_TOOL_AREAS_study common study)
set(LEAF_PROBE_TOOL_AREAS_track_leaves common perception)
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/tools/*.cpp)
foreach(source ${TOOL_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
  if(DEFINED LEAF_PROBE_TOOL_AREAS_${name})
    list(TRANSFORM LEAF_PROBE_TOOL_AREAS_${name} PREPEND leaf_probe_ OUTPUT_VARIABLE tool_libs)
  elseif(name IN_LIST LEAF_PROBE_SIM_TOOLS)
    set(tool_libs leaf_probe_core)
  else()
    set(tool_libs leaf_probe_product)
  endif()
  target_link_libraries(${name} ${tool_libs} Boost::program_options)
  target_link_options(${name} PRIVATE LINKER:--as-needed)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  install(TARGETS ${name} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endforeach()

# ---------------------------------------------------------------------------------------------------------------
# Tests. Unit tests (gtest, no roscore): test/unit/<name>_test.cpp -> build/tests/unit/<name>_test. Test-only
# oracles (FCL, KDL, OMPL) are linked here and never into the libraries.
if(CATKIN_ENABLE_TESTING)
  find_package(GTest REQUIRED)
  find_package(fcl REQUIRED)
  find_package(ompl REQUIRED)
  find_package(orocos_kdl REQUIRED)
  find_package(kdl_parser REQUIRED)
  find_package(benchmark REQUIRED)
  # PCL's algorithm libraries are oracles too (region_growing_test compares with pcl::RegionGrowing).
  set(TEST_ORACLE_LIBS fcl ${OMPL_LIBRARIES} ${orocos_kdl_LIBRARIES} ${kdl_parser_LIBRARIES} ${PCL_LIBRARIES})
  set(TEST_ORACLE_INCLUDES ${OMPL_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS} ${kdl_parser_INCLUDE_DIRS})

  set(LEAF_PROBE_TEST_AREAS_study_db_test common study)
  set(LEAF_PROBE_TEST_AREAS_profile_input_test common perception)
  set(LEAF_PROBE_TEST_AREAS_parallel_test common)
  # The job's stages are tested over fakes: the probing area alone (it links its own dependencies).
  foreach(stage_test arm_motion_test job_config_test job_events_test plant_scanning_test probing_stage_test)
    set(LEAF_PROBE_TEST_AREAS_${stage_test} probing)
  endforeach()
  file(GLOB UNIT_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/unit/*_test.cpp)
  foreach(source ${UNIT_TEST_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_include_directories(${name} SYSTEM PRIVATE ${TEST_ORACLE_INCLUDES})
    target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
    # LEAF_PROBE_TEST_AREAS_<name>: the areas a test uses, without the oracles (default: all areas and oracles).
    if(DEFINED LEAF_PROBE_TEST_AREAS_${name})
      list(TRANSFORM LEAF_PROBE_TEST_AREAS_${name} PREPEND leaf_probe_ OUTPUT_VARIABLE test_libs)
    else()
      set(test_libs leaf_probe_core ${TEST_ORACLE_LIBS})
    endif()
    target_link_libraries(${name} ${test_libs} GTest::gtest GTest::gtest_main)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/unit)
  endforeach()

  # Integration tests (rostest): test/integration/<name>_itest.cpp are gtest nodes started by <name>.test.
  file(GLOB INTEGRATION_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/integration/*_itest.cpp)
  foreach(source ${INTEGRATION_TEST_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
    target_link_libraries(${name} leaf_probe_ros_sim GTest::gtest)
  endforeach()

  # Benchmarks: test/bench/<name>.cpp -> build/bench/<name>.
  file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/bench/*.cpp)
  foreach(source ${BENCH_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_include_directories(${name} SYSTEM PRIVATE ${TEST_ORACLE_INCLUDES})
    target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
    target_link_libraries(${name} leaf_probe_core ${TEST_ORACLE_LIBS} benchmark::benchmark)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  endforeach()

  # ROS scenario benchmarks: test/bench/ros/<name>.cpp -> a node in the package (started by a launch file there).
  file(GLOB ROS_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/bench/ros/*.cpp)
  foreach(source ${ROS_BENCH_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_compile_options(${name} PRIVATE ${LEAF_PROBE_WARNINGS})
    target_link_libraries(${name} leaf_probe_ros_sim)
  endforeach()
  # Whole-process baseline of segment_leaves: the paper's pipeline as a plain PCL program, linked as PCL users do.
  add_executable(plain_pcl_segment_leaves ${PROJECT_SOURCE_DIR}/test/bench/baseline/plain_pcl_segment_leaves.cpp)
  target_compile_options(plain_pcl_segment_leaves PRIVATE ${LEAF_PROBE_WARNINGS})
  target_include_directories(plain_pcl_segment_leaves SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(plain_pcl_segment_leaves ${PCL_LIBRARIES} nlohmann_json::nlohmann_json)
  set_target_properties(plain_pcl_segment_leaves PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  install(TARGETS plain_pcl_segment_leaves RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endif()

install(TARGETS ${LEAF_PROBE_AREA_LIBRARIES} leaf_probe_product leaf_probe_core leaf_probe_ros leaf_probe_ros_sim LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(DIRECTORY include/leaf_probe/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# The launch files build robot_description with this wrapper around the calibrated_urdf tool; they find it as
# $(find leaf_probe)/scripts/calibrated_urdf, so it goes beside them in share/, not to bin/.
#catkin_lint: ignore_once wrong_bin_install_destination
install(PROGRAMS scripts/calibrated_urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/scripts)
