# core/geometry: see core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
