# arcfilter::simulation: the power-line flight simulator behind pcd_simulate.
find_package(nlohmann_json 3 REQUIRED)

add_library(arcfilter_simulation
  scene.cpp
  environment.cpp
  models.cpp
  lidar.cpp
  simulator.cpp
)
add_library(arcfilter::simulation ALIAS arcfilter_simulation)
target_include_directories(arcfilter_simulation PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(arcfilter_simulation PUBLIC arcfilter::arcfilter nlohmann_json::nlohmann_json)
find_package(Threads REQUIRED)
target_link_libraries(arcfilter_simulation PRIVATE Threads::Threads)
target_compile_features(arcfilter_simulation PUBLIC cxx_std_17)
set_target_properties(arcfilter_simulation PROPERTIES EXPORT_NAME simulation)

# The ray caster is the hot loop of the simulation tests; in a sanitizer build (-O1) they took
# five minutes each. Optimise it fully there: it stays instrumented, only faster.
if(CMAKE_BUILD_TYPE STREQUAL "Sanitize")
  target_compile_options(arcfilter_simulation PRIVATE -O2)
endif()
