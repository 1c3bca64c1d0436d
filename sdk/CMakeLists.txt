# sdk: host-side tools and libraries (CSV I/O, synthetic logs, the uwbctl command).
find_package(CLI11 CONFIG REQUIRED)
find_package(tomlplusplus REQUIRED)

add_subdirectory(csv)
add_subdirectory(synth)
add_subdirectory(cpp)       # uwb_client: C++ client of the API (installed package)
add_subdirectory(python)    # uwb_client Python package (stubs generated at build time)
add_subdirectory(uwbctl)
