# Installs the build tree into a scratch prefix, builds a downstream project against it with
# find_package(arcfilter), and runs the README's pipeline example from there.
foreach(var BUILD_DIR SOURCE_DIR WORK_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run_package_test.cmake: -D${var}=... is required")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
if(NOT EXISTS ${prefix}/lib/cmake/arcfilter/arcfilterConfig.cmake AND
   NOT EXISTS ${prefix}/lib/x86_64-linux-gnu/cmake/arcfilter/arcfilterConfig.cmake)
  message(FATAL_ERROR "no arcfilterConfig.cmake under ${prefix}")
endif()
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/test/package -B ${WORK_DIR}/build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
    -DEXAMPLE_SOURCE=${SOURCE_DIR}/examples/pipeline.cpp
    # A sanitizer build's library needs the same runtime in the downstream link.
    "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}")
run(${CMAKE_COMMAND} --build ${WORK_DIR}/build -j 2)
run(${WORK_DIR}/build/pipeline)
run(${WORK_DIR}/build/old_include_paths)
