# tests/support: helpers shared by cross-component tests and bench/ (header-only ones need no target).
# uwb_gateway_cosim: the simulated site and the gateway core in lockstep (gateway_cosim.h).
if(TARGET uwbd_gateway_core AND TARGET uwb_uwbsim)
  add_library(uwb_gateway_cosim STATIC gateway_cosim.cpp)
  target_include_directories(uwb_gateway_cosim PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(uwb_gateway_cosim PUBLIC uwbd_gateway_core uwb_uwbsim)
  uwb_warnings(uwb_gateway_cosim)
endif()
