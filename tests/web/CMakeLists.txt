# tests/web: the dashboard's tests, labelled `web` (only with UWB_BUILD_WEB, see cmake/UwbWeb.cmake).
#   web_unit_test       Vitest unit tests (`npm test` in web/)
#   web_typecheck_test  `npm run typecheck` (tsc --noEmit)
#   web_e2e_test        web/e2e/run.mjs: Debian's Chromium (playwright-core) against real uwbd and
#                       uwbsim processes serving the built dashboard; screenshots go to
#                       <build>/web-e2e-artifacts/.
if(NOT UWB_BUILD_WEB OR NOT UWB_BUILD_TESTS)
  return()
endif()

add_test(NAME web_unit_test COMMAND "${UWB_NPM}" test WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}/web")
add_test(NAME web_typecheck_test COMMAND "${UWB_NPM}" run typecheck WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}/web")
set_tests_properties(web_unit_test web_typecheck_test PROPERTIES LABELS web TIMEOUT 300)

add_test(NAME web_e2e_test
  COMMAND "${UWB_NODE}" "${CMAKE_SOURCE_DIR}/web/e2e/run.mjs"
    --uwbd "$<TARGET_FILE:uwbd>" --uwbsim "$<TARGET_FILE:uwbsim>" --uwbctl "$<TARGET_FILE:uwbctl>" --web "${UWB_WEB_DIR}"
    --scenario "${CMAKE_SOURCE_DIR}/firmware/sim/scenarios/paper-room.toml"
    --artifacts "${CMAKE_BINARY_DIR}/web-e2e-artifacts"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}/web/e2e")
# Real-time simulated boards and a browser: run alone so a loaded machine does not starve them.
set_tests_properties(web_e2e_test PROPERTIES LABELS web TIMEOUT 900 RUN_SERIAL TRUE)
