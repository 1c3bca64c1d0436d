# sdk/cpp: uwb_client, the C++ client library of uwbd's API, installed as a CMake package:
#   find_package(uwb_client CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE uwb::uwb_client)
# Install only this package: cmake --install <build> --component uwb_client --prefix <dir>
include(CMakePackageConfigHelpers)
include(GNUInstallDirs)

add_library(uwb_client STATIC src/client.cpp)
add_library(uwb::uwb_client ALIAS uwb_client)
target_include_directories(uwb_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(uwb_client PUBLIC uwb_proto_api)
target_compile_features(uwb_client PUBLIC cxx_std_17)
uwb_warnings(uwb_client)

install(TARGETS uwb_client uwb_proto_api EXPORT uwb_clientTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT uwb_client
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/uwb_client DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT uwb_client)
set(_api_headers "")
foreach(p ${UWB_API_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" _stem ${p})
  list(APPEND _api_headers ${UWB_PROTO_GEN_DIR}/${_stem}.pb.h ${UWB_PROTO_GEN_DIR}/${_stem}.grpc.pb.h)
endforeach()
install(FILES ${_api_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/uwb/v1 COMPONENT uwb_client)
install(FILES ${UWB_PROTO_GEN_DIR}/google/api/http.pb.h ${UWB_PROTO_GEN_DIR}/google/api/annotations.pb.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/google/api COMPONENT uwb_client)
install(EXPORT uwb_clientTargets NAMESPACE uwb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uwb_client
  COMPONENT uwb_client)
configure_package_config_file(uwb_clientConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/uwb_clientConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uwb_client)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/uwb_clientConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/uwb_clientConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/uwb_clientConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/uwb_client COMPONENT uwb_client)
