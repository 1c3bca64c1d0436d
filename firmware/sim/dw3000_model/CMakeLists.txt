# firmware/sim/dw3000_model: register-level DW3000 model (chip side of the driver's SpiBus/RadioPins)
# on the simulated Medium, and the driver-against-model tests.
add_library(uwb_dw3000_model STATIC dw3000_model.cpp)
target_include_directories(uwb_dw3000_model PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_dw3000_model PUBLIC uwb_sim uwb_dw3000)
uwb_warnings(uwb_dw3000_model)

uwb_add_test(NAME dw3000_driver_test SOURCES dw3000_driver_test.cpp LIBS uwb_dw3000_model)
