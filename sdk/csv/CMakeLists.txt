# uwb_csv: strict, fast CSV reading and writing for host tools (replay, daemon survey import).
add_library(uwb_csv STATIC
  csv_error.cpp
  csv_reader.cpp
  csv_writer.cpp
  mapped_file.cpp
)
target_include_directories(uwb_csv PUBLIC ${CMAKE_SOURCE_DIR})
uwb_warnings(uwb_csv)

uwb_add_test(NAME sdk_csv_test SOURCES csv_reader_test.cpp LIBS uwb_csv)
