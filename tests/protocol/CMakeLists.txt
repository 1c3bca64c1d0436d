# tests/protocol: golden vectors of the device protocol (protoc C++ <-> nanopb, sealed datagrams).
#
# Regenerate the committed vectors (only when the protocol changes on purpose; review the diff):
#   ninja -C <build> protocol_golden_gen && <build>/bin/protocol_golden_gen tests/protocol/golden
if(NOT UWB_BUILD_TESTS)
  return()
endif()

add_library(uwb_protocol_golden STATIC
  golden_messages.cpp
  golden_io.cpp
  golden_sealed.cpp
  nanopb_walk.cpp
)
target_include_directories(uwb_protocol_golden PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_protocol_golden PUBLIC uwb_core uwb_proto_cpp uwb_proto_nanopb)
uwb_warnings(uwb_protocol_golden)

add_executable(protocol_golden_gen golden_gen.cpp)
target_link_libraries(protocol_golden_gen PRIVATE uwb_protocol_golden)
uwb_warnings(protocol_golden_gen)

uwb_add_test(NAME protocol_golden_test SOURCES golden_test.cpp LIBS uwb_protocol_golden)
target_compile_definitions(protocol_golden_test PRIVATE
  UWB_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden")
