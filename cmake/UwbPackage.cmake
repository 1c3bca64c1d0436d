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
#   /usr/share/man/man1/{uwbd,uwbctl,uwbsim}.1.gz         [runtime] help2man, from --help
#   /lib/systemd/system/uwbd.service                     [runtime] enabled, not started (postinst)
#   /etc/uwbd/uwbd.toml                                  [runtime] conffile
#   /usr/share/doc/uwb-rtls/{copyright,changelog.gz,*.md} [runtime]
#   /usr/share/uwb-rtls/web/                             [web]     the dashboard (UWB_BUILD_WEB)
#   /usr/lib/python3/dist-packages/{uwb_client,uwb,google/api} [python] the Python SDK
# The C++ SDK (component uwb_client: static library, headers, CMake config) is not in the package.
include(GNUInstallDirs)

# Packaged programs resolve every symbol at load (lintian hardening-no-bindnow; link step only).
foreach(_prog uwbd uwbctl uwbsim)
  target_link_options(${_prog} PRIVATE LINKER:-z,relro LINKER:-z,now)
endforeach()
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
# Manual pages uwbd(1), uwbctl(1), uwbsim(1), generated from each program's --help by help2man at
# build time (target uwb_man_pages, part of all).
find_program(UWB_HELP2MAN help2man)
if(UWB_HELP2MAN)
  set(_uwb_man_pages "")
  set(_uwb_man_see_also ${CMAKE_SOURCE_DIR}/deploy/debian/man-see-also.h2m)
  set(_uwb_man_name_uwbd "uwb-rtls gateway daemon")
  set(_uwb_man_name_uwbctl "uwb-rtls command-line client")
  set(_uwb_man_name_uwbsim "uwb-rtls simulated site")
  foreach(_prog uwbd uwbctl uwbsim)
    set(_page ${CMAKE_BINARY_DIR}/deb/man/${_prog}.1.gz)
    add_custom_command(OUTPUT ${_page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/deb/man
      COMMAND sh -c [["$0" -N --no-discard-stderr --version-string="$1" --include="$2" --name="$3" "$4" | gzip -9nc > "$5"]]
              ${UWB_HELP2MAN} ${PROJECT_VERSION} ${_uwb_man_see_also} ${_uwb_man_name_${_prog}}
              $<TARGET_FILE:${_prog}> ${_page}
      DEPENDS ${_prog} ${_uwb_man_see_also}
      COMMENT "help2man: ${_prog}.1" VERBATIM)
    list(APPEND _uwb_man_pages ${_page})
  endforeach()
  add_custom_target(uwb_man_pages ALL DEPENDS ${_uwb_man_pages})
  install(FILES ${_uwb_man_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT runtime)
else()
  message(STATUS "help2man not found: no manual pages (lintian warns no-manual-page on the package)")
endif()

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
  "This package holds the gateway daemon uwbd (device protocol over UDP,\n"
  "gRPC, REST, WebSocket and the web dashboard), the command-line client\n"
  "uwbctl, the site simulator uwbsim, the systemd unit and the Python\n"
  "client module uwb_client. The service is enabled at install but starts\n"
  "only once the site is configured: edit /etc/uwbd/uwbd.toml, then\n"
  "create /etc/uwbd/configured.")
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
include(CPack)
