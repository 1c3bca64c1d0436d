# A user's project: only the installed uwb_client package, nothing from the uwb-rtls tree.
cmake_minimum_required(VERSION 3.25)
project(uwb_client_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(uwb_client 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE uwb::uwb_client)
