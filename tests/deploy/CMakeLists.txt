# tests/deploy: the shipped systemd unit and config file.
uwb_add_test(NAME uwbd_deploy_test SOURCES uwbd_service_test.cpp LIBS uwbd_app LABELS deploy)
if(TARGET uwbd_deploy_test)
  target_compile_definitions(uwbd_deploy_test PRIVATE UWB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             UWBD_BINARY="$<TARGET_FILE:uwbd>")
  add_dependencies(uwbd_deploy_test uwbd)
endif()

# The Debian package (cmake/UwbPackage.cmake): CPack, the extracted uwbd against uwbsim, the
# extracted Python SDK, lintian; as root with CI=true also dpkg -i / systemd-analyze verify /
# dpkg --purge. Needs everything the package holds built (it runs after the whole build, like CI).
find_program(UWB_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(UWB_BUILD_WEB AND TARGET uwb_client_python AND UWB_SYSTEM_PYTHON3)
  add_test(NAME uwb_package_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                   ${UWB_SYSTEM_PYTHON3})
  # RUN_SERIAL: lintian is CPU-heavy and the root variant installs into the live system.
  set_tests_properties(uwb_package_test PROPERTIES TIMEOUT 480 LABELS "package" RUN_SERIAL ON)
else()
  message(STATUS "uwb_package_test not registered: it needs UWB_BUILD_WEB, the Python SDK and /usr/bin/python3")
endif()
