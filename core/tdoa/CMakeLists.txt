# core/tdoa: TDoA positioning maths (clock sync against a reference anchor, TDoA multilateration).
# See docs/tdoa.md and core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(clock_sync.cpp tdoa_multilateration.cpp)
uwb_core_test(core_tdoa_test clock_sync_test.cpp tdoa_multilateration_test.cpp)
# The same tests against the float, no-exceptions, no-RTTI build a board uses.
uwb_add_test(NAME core_tdoa_mcu_test SOURCES clock_sync_test.cpp tdoa_multilateration_test.cpp LIBS uwb_core_mcu)
