# core/geometry: see core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(anchor_geometry.cpp anchor_limits.cpp information.cpp multilateration.cpp dop.cpp site_bounds.cpp)
uwb_core_test(core_geometry_test multilateration_test.cpp anchor_limits_test.cpp site_bounds_test.cpp)
# The same tests against the float, no-exceptions, no-RTTI build a board uses.
uwb_add_test(NAME core_geometry_mcu_test SOURCES multilateration_test.cpp anchor_limits_test.cpp site_bounds_test.cpp LIBS uwb_core_mcu)
