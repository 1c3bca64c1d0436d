# firmware: platform interfaces (hal), portable firmware logic (app) and the host platform (sim).
add_subdirectory(hal)
add_subdirectory(drivers)
add_subdirectory(app)
add_subdirectory(sim)
add_subdirectory(sim/uwbsim)
