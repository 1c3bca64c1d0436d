# uwb_synth: synthetic range logs (tests, benchmark, data/samples); gen-range-log writes them to files.
add_library(uwb_synth STATIC range_log_synth.cpp)
target_include_directories(uwb_synth PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(uwb_synth PUBLIC uwb_csv Eigen3::Eigen)
uwb_warnings(uwb_synth)

add_executable(gen-range-log gen_range_log.cpp)
target_link_libraries(gen-range-log PRIVATE uwb_synth CLI11::CLI11)
uwb_warnings(gen-range-log)
