# daemon/app: the process shell of uwbd (settings, logging, state dir and key, systemd, Daemon) and
# the `uwbd` executable.
# The state directory and gateway key alone (daemon/firmware uses it without the process shell).
add_library(uwbd_state_dir STATIC state_dir.cpp)
target_include_directories(uwbd_state_dir PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_state_dir PUBLIC uwb_core PkgConfig::SODIUM)
uwb_warnings(uwbd_state_dir)

add_library(uwbd_app STATIC settings.cpp logging.cpp systemd_notify.cpp daemon.cpp)
target_include_directories(uwbd_app PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_app PUBLIC uwbd_state_dir uwbd_http uwbd_hub uwbd_metrics uwbd_store uwb_core spdlog::spdlog protobuf::libprotobuf
                      tomlplusplus::tomlplusplus CLI11::CLI11 Boost::headers PkgConfig::SYSTEMD
                      PkgConfig::SODIUM Threads::Threads)
target_compile_definitions(uwbd_app PRIVATE UWBD_VERSION="${PROJECT_VERSION}")
uwb_warnings(uwbd_app)

add_executable(uwbd main.cpp)
target_link_libraries(uwbd PRIVATE uwbd_app uwbd_gateway uwbd_api uwbd_mqtt uwbd_omlox)
target_compile_definitions(uwbd PRIVATE UWBD_VERSION="${PROJECT_VERSION}")
uwb_warnings(uwbd)

uwb_add_test(NAME uwbd_app_test
  SOURCES settings_test.cpp logging_test.cpp state_dir_test.cpp daemon_test.cpp
  LIBS uwbd_app uwb_proto_cpp)
