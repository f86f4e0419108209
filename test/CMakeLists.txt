find_package(GTest REQUIRED)
include(GoogleTest)

# Real frames under ../shared/data are optional: suites that read them skip when absent.
get_filename_component(ARCFILTER_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

function(arcfilter_add_test name)
  add_executable(${name} ${ARGN})
  # The suites check our PCD reader and writer against pcl::io, so they link pcl_io themselves.
  target_link_libraries(${name} PRIVATE arcfilter::arcfilter pcl_io GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ARCFILTER_SHARED_DATA_DIR="${ARCFILTER_SHARED_DATA_DIR}"
    ARCFILTER_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    ARCFILTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

arcfilter_add_test(test_ror test_ror.cpp)
arcfilter_add_test(test_lior test_lior.cpp)
arcfilter_add_test(test_dror test_dror.cpp)
arcfilter_add_test(test_dsor test_dsor.cpp)
arcfilter_add_test(test_range_aware_temporal_filter test_range_aware_temporal_filter.cpp)
arcfilter_add_test(test_temporal_probabilistic_radius_filter test_temporal_probabilistic_radius_filter.cpp)
arcfilter_add_test(test_scan_buffer test_scan_buffer.cpp)
arcfilter_add_test(test_pose_file test_pose_file.cpp)
arcfilter_add_test(test_sequence_reader test_sequence_reader.cpp)
arcfilter_add_test(test_octomap_batch_sink test_octomap_batch_sink.cpp)
arcfilter_add_test(test_evaluation test_evaluation.cpp)
arcfilter_add_test(test_velodyne_pcap test_velodyne_pcap.cpp)
if(TARGET pcd_filter)
  find_package(nlohmann_json 3 REQUIRED)
  arcfilter_add_test(test_pcd_filter test_pcd_filter.cpp)
  target_link_libraries(test_pcd_filter PRIVATE nlohmann_json::nlohmann_json)
  target_compile_definitions(test_pcd_filter PRIVATE PCD_FILTER_EXE="$<TARGET_FILE:pcd_filter>")
  target_compile_definitions(test_pcd_filter PRIVATE PCD_EVALUATE_EXE="$<TARGET_FILE:pcd_evaluate>"
                             PCD_SIMULATE_EXE="$<TARGET_FILE:pcd_simulate>")
  add_dependencies(test_pcd_filter pcd_filter pcd_evaluate pcd_simulate)
  arcfilter_add_test(test_bad_inputs test_bad_inputs.cpp)
  target_link_libraries(test_bad_inputs PRIVATE nlohmann_json::nlohmann_json)
  target_compile_definitions(test_bad_inputs PRIVATE PCD_FILTER_EXE="$<TARGET_FILE:pcd_filter>")
  add_dependencies(test_bad_inputs pcd_filter)
  arcfilter_add_test(test_pcap_filter test_pcap_filter.cpp)
  target_link_libraries(test_pcap_filter PRIVATE nlohmann_json::nlohmann_json)
  target_compile_definitions(test_pcap_filter PRIVATE PCD_FILTER_EXE="$<TARGET_FILE:pcd_filter>")
  add_dependencies(test_pcap_filter pcd_filter)
endif()

# Bags: written by the test itself with rosbag, read by RosBagSource and pcd_filter.
if(TARGET arcfilter_ros AND TARGET pcd_filter)
  arcfilter_add_test(test_ros_bag test_ros_bag.cpp)
  target_include_directories(test_ros_bag SYSTEM PRIVATE ${rosbag_INCLUDE_DIRS} ${tf2_msgs_INCLUDE_DIRS}
                             ${sensor_msgs_INCLUDE_DIRS} ${nav_msgs_INCLUDE_DIRS})
  target_link_libraries(test_ros_bag PRIVATE arcfilter::ros ${rosbag_LIBRARIES} nlohmann_json::nlohmann_json)
  target_compile_definitions(test_ros_bag PRIVATE PCD_FILTER_EXE="$<TARGET_FILE:pcd_filter>"
                             PCD_EVALUATE_EXE="$<TARGET_FILE:pcd_evaluate>")
  add_dependencies(test_ros_bag pcd_filter pcd_evaluate)
  if(TARGET arcfilter_node)
    # The node, fed the bag by rosbag play on a roscore of its own.
    target_compile_definitions(test_ros_bag PRIVATE ARCFILTER_NODE_EXE="$<TARGET_FILE:arcfilter_node>"
                               ROS_NODE_PLAY="${PROJECT_SOURCE_DIR}/scripts/ros_node_play.sh"
                               ARCFILTER_LAUNCH="${PROJECT_SOURCE_DIR}/examples/arcfilter.launch"
                               ARCFILTER_ROS_PACKAGE_PATH="${CMAKE_BINARY_DIR}/ros")
    add_dependencies(test_ros_bag arcfilter_node)
    if(TARGET pcd_simulate)
      target_compile_definitions(test_ros_bag PRIVATE PCD_SIMULATE_EXE="$<TARGET_FILE:pcd_simulate>")
      add_dependencies(test_ros_bag pcd_simulate)
    endif()
  endif()
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_simulation.cpp)
  arcfilter_add_test(test_simulation test_simulation.cpp)
  target_link_libraries(test_simulation PRIVATE arcfilter::simulation)
endif()

# The installed package works for a downstream project (find_package + arcfilter::arcfilter).
add_test(NAME package.downstream_find_package
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_test
          "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}" "-DLINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_package_test.cmake)
set_tests_properties(package.downstream_find_package PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

find_package(Python3 COMPONENTS Interpreter)

# Every include path of arcfilter 0.1 still compiles (each forwards to its header's new place).
set(old_includes "")
list(LENGTH ARCFILTER_DEPRECATED_HEADERS n)
math(EXPR last "${n} - 1")
foreach(i RANGE 0 ${last} 2)
  list(GET ARCFILTER_DEPRECATED_HEADERS ${i} old)
  string(APPEND old_includes "#include <arcfilter/${old}>\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/old_include_paths.cpp
     CONTENT "${old_includes}int main () { return arcfilter::SequenceReader::naturalLess (\"2\", \"10\") ? 0 : 1; }\n")
add_executable(test_old_include_paths ${CMAKE_CURRENT_BINARY_DIR}/old_include_paths.cpp)
target_link_libraries(test_old_include_paths PRIVATE arcfilter::arcfilter)
target_compile_definitions(test_old_include_paths PRIVATE ARCFILTER_NO_DEPRECATED_INCLUDE_WARNING)
add_test(NAME include.old_paths_forward COMMAND test_old_include_paths)

# The manual against the project: every documented option exists in its tool's --help, every
# relative link resolves, the README's results table is docs/results/summary.md, no file speaks
# of how the project was built, and docs/cli.md is what the tools' --help print.
if(Python3_Interpreter_FOUND)
  foreach(check links results history)
    add_test(NAME docs.${check} COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_docs.py ${check})
  endforeach()
  if(TARGET pcd_filter AND TARGET pcd_evaluate AND TARGET pcd_snapshot AND TARGET pcd_simulate AND TARGET pcd_inject_arcs)
    add_test(NAME docs.options COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_docs.py options
             --build ${PROJECT_BINARY_DIR})
    add_test(NAME docs.cli_matches_help COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/cli_docs.py
             --build ${PROJECT_BINARY_DIR} --check)
  endif()
endif()

# The README shows examples/pipeline.cpp verbatim.
add_test(NAME readme.example_matches_source
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md
          -DSOURCE=${PROJECT_SOURCE_DIR}/examples/pipeline.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_example_check.cmake)

if(TARGET pcd_snapshot AND TARGET pcd_filter AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_snapshot.cpp)
  arcfilter_add_test(test_snapshot test_snapshot.cpp)
  target_link_libraries(test_snapshot PRIVATE arcfilter::render)
  target_compile_definitions(test_snapshot PRIVATE
    PCD_SNAPSHOT_EXE="$<TARGET_FILE:pcd_snapshot>" PCD_FILTER_EXE="$<TARGET_FILE:pcd_filter>")
  add_dependencies(test_snapshot pcd_filter pcd_snapshot)
endif()

# Fuzz targets: replay the seed corpus and past crashes in every normal build.
option(ARCFILTER_FUZZ "Also build the libFuzzer binaries (needs clang)" OFF)
add_subdirectory(${PROJECT_SOURCE_DIR}/fuzz ${CMAKE_BINARY_DIR}/fuzz)

# The experiment runner (scripts/reproduce_paper.py) on a tiny configuration.
if(Python3_Interpreter_FOUND AND TARGET pcd_simulate AND TARGET pcd_filter AND TARGET pcd_evaluate)
  add_test(NAME reproduce_paper.tiny
    COMMAND ${CMAKE_COMMAND} -DPYTHON=${Python3_EXECUTABLE}
            -DSCRIPT=${PROJECT_SOURCE_DIR}/scripts/reproduce_paper.py -DBUILD_DIR=${PROJECT_BINARY_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/reproduce_tiny
            -P ${CMAKE_CURRENT_SOURCE_DIR}/test_reproduce.cmake)
  set_tests_properties(reproduce_paper.tiny PROPERTIES TIMEOUT 90)
endif()
arcfilter_add_test(test_registration_check test_registration_check.cpp)
arcfilter_add_test(test_sensor_geometry test_sensor_geometry.cpp)
