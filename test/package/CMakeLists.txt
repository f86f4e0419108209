# A downstream project: what a user writes to use an installed arcfilter.
cmake_minimum_required(VERSION 3.25)
project(arcfilter_downstream LANGUAGES C CXX)
find_package(arcfilter 0.1 REQUIRED)
add_executable(pipeline ${EXAMPLE_SOURCE})
target_link_libraries(pipeline PRIVATE arcfilter::arcfilter)

# The include paths of arcfilter 0.1 still compile against the installed package.
add_executable(old_include_paths old_include_paths.cpp)
target_link_libraries(old_include_paths PRIVATE arcfilter::arcfilter)
target_compile_definitions(old_include_paths PRIVATE ARCFILTER_NO_DEPRECATED_INCLUDE_WARNING)
