# The web dashboard (web/, an npm project built by Vite) as part of the CMake build.
#
# UWB_BUILD_WEB (default ON when `npm` is found and web/node_modules exists, i.e. after
# deploy/install-deps.sh ran `npm ci`): target `web`, part of ALL, runs
# `npm run build -- --outDir <build>/web` whenever a file of the web project changes; uwbd serves
# that directory with `--web-root <build>/web`. The ctest tests (label `web`) are in tests/web/.
# Variables for them: UWB_NPM, UWB_NODE, UWB_WEB_DIR (the built files), UWB_WEB_STAMP.
find_program(UWB_NPM npm)
find_program(UWB_NODE node)
set(_uwb_web_default OFF)
if(UWB_NPM AND UWB_NODE AND EXISTS "${CMAKE_SOURCE_DIR}/web/node_modules")
  set(_uwb_web_default ON)
endif()
option(UWB_BUILD_WEB "Build the web dashboard (npm) and its tests" ${_uwb_web_default})

set(UWB_WEB_DIR "${CMAKE_BINARY_DIR}/web")
set(UWB_WEB_STAMP "${CMAKE_BINARY_DIR}/web.stamp")

if(UWB_BUILD_WEB)
  if(NOT UWB_NPM OR NOT UWB_NODE)
    message(FATAL_ERROR "UWB_BUILD_WEB is ON but node/npm were not found: run deploy/install-deps.sh "
                        "or configure with -DUWB_BUILD_WEB=OFF")
  endif()
  if(NOT EXISTS "${CMAKE_SOURCE_DIR}/web/node_modules")
    message(FATAL_ERROR "UWB_BUILD_WEB is ON but web/node_modules is missing: run deploy/install-deps.sh "
                        "(it runs `npm ci` in web/) or configure with -DUWB_BUILD_WEB=OFF")
  endif()
  # Every source of the web project except the e2e tests, node_modules and outputs.
  file(GLOB_RECURSE _uwb_web_sources CONFIGURE_DEPENDS
    "${CMAKE_SOURCE_DIR}/web/src/*" "${CMAKE_SOURCE_DIR}/web/public/*")
  file(GLOB _uwb_web_top CONFIGURE_DEPENDS
    "${CMAKE_SOURCE_DIR}/web/*.html" "${CMAKE_SOURCE_DIR}/web/*.json" "${CMAKE_SOURCE_DIR}/web/*.ts"
    "${CMAKE_SOURCE_DIR}/web/*.js" "${CMAKE_SOURCE_DIR}/web/*.mjs")
  add_custom_command(
    OUTPUT "${UWB_WEB_STAMP}"
    COMMAND "${UWB_NPM}" run --silent build -- --outDir "${UWB_WEB_DIR}" --emptyOutDir --logLevel warn
    COMMAND "${CMAKE_COMMAND}" -E touch "${UWB_WEB_STAMP}"
    WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}/web"
    DEPENDS ${_uwb_web_sources} ${_uwb_web_top}
    COMMENT "Building the web dashboard into ${UWB_WEB_DIR}"
    VERBATIM)
  add_custom_target(web ALL DEPENDS "${UWB_WEB_STAMP}")
  include(GNUInstallDirs)
  install(DIRECTORY "${UWB_WEB_DIR}/" DESTINATION "${CMAKE_INSTALL_DATADIR}/uwb-rtls/web" COMPONENT web)
endif()
