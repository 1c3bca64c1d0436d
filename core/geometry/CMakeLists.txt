# core/geometry: see core/CMakeLists.txt for uwb_core_sources() and uwb_core_test().
uwb_core_sources(anchor_geometry.cpp information.cpp multilateration.cpp dop.cpp)
