# core/ranging: see core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(twr.cpp range_bias.cpp rx_power.cpp)
uwb_core_test(core_ranging_test twr_test.cpp range_bias_test.cpp rx_power_test.cpp)
