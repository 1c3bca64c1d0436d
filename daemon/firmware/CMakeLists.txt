# daemon/firmware (issue 14): the firmware repository (signed images: blobs in the state directory,
# metadata in the store), release key files, and the ChunkServer that paces images out to boards.
find_package(spdlog REQUIRED)

# Release key files and image signing: shared with uwbctl (no store, no daemon).
add_library(uwb_release_key_file STATIC release_key_file.cpp image_signing.cpp)
target_include_directories(uwb_release_key_file PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_release_key_file PUBLIC uwb_core PRIVATE PkgConfig::SODIUM)
uwb_warnings(uwb_release_key_file)

add_library(uwbd_firmware STATIC image_upload.cpp firmware_repository.cpp chunk_server.cpp)
target_include_directories(uwbd_firmware PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwbd_firmware
  PUBLIC uwb_release_key_file uwbd_store uwbd_metrics uwb_core uwb_proto_cpp
  PRIVATE uwbd_state_dir spdlog::spdlog)
uwb_warnings(uwbd_firmware)

uwb_add_test(NAME uwbd_firmware_test
  SOURCES firmware_repository_test.cpp chunk_server_test.cpp release_key_file_test.cpp
  LIBS uwbd_firmware uwbd_state_dir)
