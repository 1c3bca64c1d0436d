# firmware: platform interfaces (hal), portable firmware logic (app), the host platform (sim) and
# the MCU proof (mcu: ctests that cross-build and run the portable firmware on a Cortex-M4F).
add_subdirectory(hal)
add_subdirectory(drivers)
add_subdirectory(app)
add_subdirectory(sim)
add_subdirectory(sim/uwbsim)
add_subdirectory(mcu)
