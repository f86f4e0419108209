cmake_minimum_required(VERSION 3.25)
# C is enabled because Debian's VTK (pulled in through PCL) looks for MPI::MPI_C.
project(arcfilter VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Transient electric-arc noise filtering for LiDAR maps, as PCL filters")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(ARCFILTER_BUILD_APPS "Build the command-line tools" ON)
option(ARCFILTER_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ARCFILTER_BUILD_BENCHMARKS "Build the Google Benchmark suites" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PCL 1.10 REQUIRED COMPONENTS common io search kdtree filters registration)
find_package(octomap 1.9 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# The PCD reader's binary_compressed blocks. Debian's liblzf-dev ships this config and its
# liblzf::liblzf target; PCL's own copy of the algorithm lives in pcl_io, which would bring VTK,
# OpenNI and boost into the start-up of every program (about 60 ms of dynamic loading).
find_package(liblzf 3 CONFIG REQUIRED)
# Velodyne packet captures (.pcap, .pcapng). Debian's libpcap-dev ships libpcap.pc.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)

# PCL's config exports plain -D/-I flags; keep them off our own warning set.
add_compile_options(-Wall -Wextra)

# Grouped by stage, as data flows: read (io) -> filter (filters) -> sink (map) -> report
# (pipeline, evaluation).
add_library(arcfilter
  src/common/point_types.cpp
  src/io/atomic_file.cpp
  src/io/output_guard.cpp
  src/io/output_folder.cpp
  src/io/pcd_parser.cpp
  src/io/pose_file.cpp
  src/io/pcap_reader.cpp
  src/io/velodyne_calibration.cpp
  src/io/velodyne_packet.cpp
  src/io/velodyne_pcap_source.cpp
  src/io/sequence_reader.cpp
  src/io/pcd_sequence_writer.cpp
  src/io/scan_prefetcher.cpp
  src/filters/ror.cpp
  src/filters/lior.cpp
  src/filters/dror.cpp
  src/filters/dsor.cpp
  src/filters/range_aware_temporal_filter.cpp
  src/filters/ratf/voxel_map.cpp
  src/filters/ratf/free_space.cpp
  src/filters/ratf/track_store.cpp
  src/filters/ratf/mount_store.cpp
  src/filters/ratf/shadow_index.cpp
  src/filters/ratf/disc_plane.cpp
  src/filters/temporal_probabilistic_radius_filter.cpp
  src/filters/scan_buffer.cpp
  src/filters/voxel_grid_index.cpp
  src/filters/filter_factory.cpp
  src/filters/sensor_geometry.cpp
  src/map/octomap_batch_sink.cpp
  src/map/octomap_io.cpp
  src/pipeline/stage_timer.cpp
  src/pipeline/run_metrics.cpp
  src/pipeline/ordered_executor.cpp
  src/pipeline/pipeline.cpp
  src/pipeline/registration_check.cpp
  src/evaluation/evaluation.cpp
)
add_library(arcfilter::arcfilter ALIAS arcfilter)
# The commit, for the metrics of a run (read at configure time).
set(ARCFILTER_GIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short HEAD WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                  OUTPUT_VARIABLE ARCFILTER_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT ARCFILTER_GIT)
    set(ARCFILTER_GIT "unknown")
  endif()
endif()
configure_file(cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/arcfilter/version.h @ONLY)
target_include_directories(arcfilter PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(arcfilter PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
include(cmake/deprecated_headers.cmake)
arcfilter_generate_deprecated_headers(${CMAKE_CURRENT_BINARY_DIR}/include)
target_include_directories(arcfilter SYSTEM PUBLIC ${PCL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(arcfilter PUBLIC ${PCL_DEFINITIONS})
# No pcl_io: the library reads and writes PCD itself. Tests and tools that use pcl::io link it.
target_link_libraries(arcfilter PUBLIC
  pcl_common pcl_search pcl_kdtree pcl_filters pcl_registration FLANN::FLANN octomap octomath Eigen3::Eigen)
target_link_libraries(arcfilter PRIVATE nlohmann_json::nlohmann_json liblzf::liblzf PkgConfig::PCAP)
target_compile_features(arcfilter PUBLIC cxx_std_17)
set_target_properties(arcfilter PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR} EXPORT_NAME arcfilter)

# The scan simulator: a library (its particle model is reused on real frames) plus pcd_simulate.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/simulation/CMakeLists.txt)
  add_subdirectory(src/simulation)
endif()

# Rendering (VTK) is a separate target so a user who only wants a filter gets no VTK.
option(ARCFILTER_BUILD_RENDER "Build the VTK snapshot library and pcd_snapshot" ON)
if(ARCFILTER_BUILD_RENDER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/render/CMakeLists.txt)
  add_subdirectory(src/render)
endif()
if(TARGET arcfilter_render)
  set(ARCFILTER_WITH_RENDER TRUE)
else()
  set(ARCFILTER_WITH_RENDER FALSE)
endif()

include(cmake/ros.cmake)

if(ARCFILTER_BUILD_APPS)
  add_subdirectory(apps)
  add_executable(arcfilter_example examples/pipeline.cpp)
  target_link_libraries(arcfilter_example PRIVATE arcfilter::arcfilter)
  set_target_properties(arcfilter_example PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/examples)
endif()

if(ARCFILTER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()

if(ARCFILTER_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# ---- install and package config ----
install(TARGETS arcfilter EXPORT arcfilterTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/arcfilter DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# version.h and the forwarding headers of the old include paths.
install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/include/arcfilter DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(ARCFILTER_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/arcfilter)
install(EXPORT arcfilterTargets NAMESPACE arcfilter:: DESTINATION ${ARCFILTER_CMAKE_DIR})
configure_package_config_file(cmake/arcfilterConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/arcfilterConfig.cmake
  INSTALL_DESTINATION ${ARCFILTER_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/arcfilterConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/arcfilterConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/arcfilterConfigVersion.cmake
        DESTINATION ${ARCFILTER_CMAKE_DIR})
