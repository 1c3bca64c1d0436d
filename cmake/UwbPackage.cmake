# Install rules of the gateway and the Debian package (CPack DEB), docs/operations.md
# ("Installing the Debian package").
#
#   cmake --build --preset <preset> --target package   ->  <build>/uwb-rtls_<version>_amd64.deb
#
# (`package` builds `all` first; deploy/build-deb.sh builds only what the package holds.) The package
# is built by CPack from these install() rules rather than from a debian/ directory: the rules are
# the same ones `cmake --install` uses, so a source install and the package cannot drift apart, and
# no second build system (debhelper) has to know the CMake targets. The maintainer scripts, the
# copyright file, the changelog and the lintian overrides live in deploy/debian/.
#
# Package contents (prefix /usr; component in brackets):
#   /usr/bin/uwbd, uwbctl, uwbsim                        [runtime]
#   /lib/systemd/system/uwbd.service                     [runtime] enabled, not started (postinst)
#   /etc/uwbd/uwbd.toml                                  [runtime] conffile
#   /usr/share/doc/uwb-rtls/{copyright,changelog.gz,*.md} [runtime]
#   /usr/share/uwb-rtls/web/                             [web]     the dashboard (UWB_BUILD_WEB)
#   /usr/lib/python3/dist-packages/{uwb_client,uwb,google/api} [python] the Python SDK
# The C++ SDK (component uwb_client: static library, headers, CMake config) is not in the package.
include(GNUInstallDirs)

install(TARGETS uwbd uwbctl uwbsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
# Debian's systemd looks in /lib/systemd/system (bookworm); the unit and the config keep absolute
# paths whatever the prefix, because the unit names /etc/uwbd/uwbd.toml and /usr/bin/uwbd.
install(FILES ${CMAKE_SOURCE_DIR}/deploy/uwbd.service DESTINATION /lib/systemd/system COMPONENT runtime)
install(FILES ${CMAKE_SOURCE_DIR}/deploy/uwbd.toml DESTINATION /etc/uwbd COMPONENT runtime)

set(UWB_DEB_DOC_DIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/uwb-rtls)
# Debian wants the changelog of a native package as changelog.gz, compressed reproducibly (-n).
set(_uwb_changelog_gz ${CMAKE_BINARY_DIR}/deb/changelog.gz)
add_custom_command(OUTPUT ${_uwb_changelog_gz}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/deb
  COMMAND sh -c "gzip -9nc '${CMAKE_SOURCE_DIR}/deploy/debian/changelog' > '${_uwb_changelog_gz}'"
  DEPENDS ${CMAKE_SOURCE_DIR}/deploy/debian/changelog VERBATIM)
add_custom_target(uwb_deb_changelog ALL DEPENDS ${_uwb_changelog_gz})
install(FILES ${CMAKE_SOURCE_DIR}/deploy/debian/copyright ${_uwb_changelog_gz}
  DESTINATION ${UWB_DEB_DOC_DIR} COMPONENT runtime)
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/docs/operations.md ${CMAKE_SOURCE_DIR}/docs/api.md
  DESTINATION ${UWB_DEB_DOC_DIR} COMPONENT runtime)
install(FILES ${CMAKE_SOURCE_DIR}/deploy/debian/uwb-rtls.lintian-overrides
  DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides RENAME uwb-rtls COMPONENT runtime)

# --- CPack DEB ------------------------------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME uwb-rtls)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "uwb-rtls")
set(CPACK_PACKAGE_CONTACT "uwb-rtls maintainers <maintainers@users.noreply.uwbrtls.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "UWB real-time location system: gateway daemon, tools and simulator")
set(CPACK_PACKAGE_DESCRIPTION
  "uwb-rtls locates UWB tags from ranges measured by fixed anchors.\n"
  "This package holds the gateway daemon uwbd (device protocol over UDP, gRPC, REST,\n"
  "WebSocket and the web dashboard), the command-line client uwbctl, the site\n"
  "simulator uwbsim, the systemd unit and the Python client module uwb_client.\n"
  "The service is enabled at install but starts only once the site is configured:\n"
  "edit /etc/uwbd/uwbd.toml, then create /etc/uwbd/configured.")
string(REPLACE ";" "" CPACK_PACKAGE_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_GROUPING ALL_COMPONENTS_IN_ONE)
set(CPACK_COMPONENTS_ALL runtime python)
if(UWB_BUILD_WEB)
  list(APPEND CPACK_COMPONENTS_ALL web)
else()
  message(WARNING "UWB_BUILD_WEB is OFF: the Debian package will have no web dashboard")
endif()
set(CPACK_DEBIAN_PACKAGE_NAME uwb-rtls)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)       # uwb-rtls_<version>_amd64.deb
set(CPACK_DEBIAN_PACKAGE_SECTION net)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://github.com/uwb-rtls/uwb-rtls")
# Library dependencies of the binaries from dpkg-shlibdeps (package dpkg-dev). The Python module's
# imports are not ELF dependencies, so its interpreter and libraries are recommended by hand.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3, python3-grpcio, python3-protobuf")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${CMAKE_SOURCE_DIR}/deploy/debian/conffiles ${CMAKE_SOURCE_DIR}/deploy/debian/postinst
  ${CMAKE_SOURCE_DIR}/deploy/debian/prerm ${CMAKE_SOURCE_DIR}/deploy/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_OUTPUT_FILE_PREFIX ${CMAKE_BINARY_DIR})
include(CPack)
