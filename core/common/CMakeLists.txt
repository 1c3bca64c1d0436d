uwb_core_sources(status.cpp)
uwb_core_test(core_common_test status_test.cpp)
