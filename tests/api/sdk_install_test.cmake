# Installs the uwb_client component of BUILD_DIR into WORK_DIR/prefix, then configures, builds and
# runs the consumer project CONSUMER_SRC against it with find_package(uwb_client).
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --component uwb_client --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
if(NOT EXISTS ${WORK_DIR}/prefix/lib/cmake/uwb_client/uwb_clientConfig.cmake
   AND NOT EXISTS ${WORK_DIR}/prefix/lib/x86_64-linux-gnu/cmake/uwb_client/uwb_clientConfig.cmake)
  message(FATAL_ERROR "no uwb_clientConfig.cmake installed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${CONSUMER_SRC} -B ${WORK_DIR}/build -G Ninja
                        -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer configure failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build -j2 RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "consumer build failed: ${rc}")
endif()
execute_process(COMMAND ${WORK_DIR}/build/consumer RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out MATCHES "UNAVAILABLE")
  message(FATAL_ERROR "consumer run: rc=${rc} output=${out}")
endif()
