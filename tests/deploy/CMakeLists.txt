# tests/deploy: the shipped systemd unit and config file.
uwb_add_test(NAME uwbd_deploy_test SOURCES uwbd_service_test.cpp LIBS uwbd_app LABELS deploy)
if(TARGET uwbd_deploy_test)
  target_compile_definitions(uwbd_deploy_test PRIVATE UWB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             UWBD_BINARY="$<TARGET_FILE:uwbd>")
  add_dependencies(uwbd_deploy_test uwbd)
endif()
