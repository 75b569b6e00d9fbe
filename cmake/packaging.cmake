# Install layout, the Debian package (CPack) and the checks of packaging/.
#
# Layout (prefix /usr):
#   /usr/bin/limo-mapper                          (install(TARGETS) in app/CMakeLists.txt)
#   /usr/lib/systemd/system/limo-mapper.service
#   /usr/lib/udev/rules.d/60-limo-mapper.rules
#   /etc/limo-mapper/limo-mapper.toml             (a conffile: dpkg keeps local edits)
#   /usr/share/limo-mapper/worlds/, sim-robot.toml (the simulated robot)
#
# The unit names /usr/bin/limo-mapper and /etc/limo-mapper/limo-mapper.toml, so the default
# install prefix is /usr (not /usr/local).
#
#   cmake --build build/release && cpack -G DEB --config build/release/CPackConfig.cmake -B out/deb
#   sudo cmake --install build/release            (the same files, without dpkg)

if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX "/usr" CACHE PATH "Install prefix (the unit file names /usr/bin)"
      FORCE)
endif()

set(LIMO_PACKAGING_DIR "${PROJECT_SOURCE_DIR}/packaging")
install(FILES "${LIMO_PACKAGING_DIR}/limo-mapper.service" DESTINATION lib/systemd/system)
install(FILES "${LIMO_PACKAGING_DIR}/60-limo-mapper.rules" DESTINATION lib/udev/rules.d)
# /etc/limo-mapper for the prefix /usr (the package, the default), <prefix>/etc/limo-mapper for
# any other (a trial install never writes to /etc). Decided at install time, when the prefix
# (cmake --install --prefix, cpack) is known.
install(CODE "
  if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(limo_config_dir \"/etc/limo-mapper\")
  else()
    set(limo_config_dir \"\${CMAKE_INSTALL_PREFIX}/etc/limo-mapper\")
  endif()
  file(INSTALL DESTINATION \"\${limo_config_dir}\" TYPE FILE
       FILES \"${PROJECT_SOURCE_DIR}/config/limo-mapper.toml\")")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/config/worlds" DESTINATION share/limo-mapper)
install(FILES "${PROJECT_SOURCE_DIR}/config/sim-robot.toml" DESTINATION share/limo-mapper
        OPTIONAL)
install(CODE "
  if(NOT CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    message(WARNING \"limo-mapper: installing to \${CMAKE_INSTALL_PREFIX}, but \"
                    \"limo-mapper.service starts /usr/bin/limo-mapper with \"
                    \"/etc/limo-mapper/limo-mapper.toml\")
  endif()")

# The Debian package.
set(LIMO_PACKAGE_MAINTAINER "limo-mapper maintainers <maintainers@limo-mapper.invalid>"
    CACHE STRING "Maintainer field of the Debian package")
set(CPACK_GENERATOR "DEB")
set(CPACK_PACKAGE_NAME "limo-mapper")
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_VENDOR "limo-mapper")
set(CPACK_PACKAGE_CONTACT "${LIMO_PACKAGE_MAINTAINER}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
# The package's prefix, whatever CMAKE_INSTALL_PREFIX the build tree has. (CPack's DEB
# generator stages the absolute /etc destination under its own DESTDIR.)
set(CPACK_PACKAGING_INSTALL_PREFIX "/usr")
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_NAME "limo-mapper")
set(CPACK_DEBIAN_FILE_NAME "DEB-DEFAULT")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${LIMO_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION "misc")
set(CPACK_DEBIAN_PACKAGE_PRIORITY "optional")
# The long description (CPack puts the summary line above it and indents it).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "limo-mapper runs on the NUC of an AgileX LIMO as a systemd service: it reads the \
T-mini Pro lidar and the chassis odometry, matches every scan against a submap (Cartographer's \
2D scan matching, solved by an allocation-free Levenberg-Marquardt solver) and writes an \
occupancy map in the ROS map_server format to /var/lib/limo-mapper. The package holds the \
binary, the systemd unit, udev rules that name the two USB-serial adapters by port, and the \
default configuration.")
# dpkg-shlibdeps adds the shared libraries' packages; the maintainer scripts need adduser.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "systemd, udev")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${LIMO_PACKAGING_DIR}/debian/conffiles;${LIMO_PACKAGING_DIR}/debian/postinst;${LIMO_PACKAGING_DIR}/debian/prerm;${LIMO_PACKAGING_DIR}/debian/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
include(CPack)

if(NOT LIMO_BUILD_TESTS)
  return()
endif()

# The udev rules, by our own parser of the rules syntax (packaging/udev_rules_test.cc), and by
# `udevadm verify` where udev has it (systemd 254 and later; Debian 12 has 252).
limo_test(NAME udev_rules_test SOURCES "${LIMO_PACKAGING_DIR}/udev_rules_test.cc"
          LABELS packaging)
find_program(LIMO_UDEVADM udevadm)
if(LIMO_UDEVADM)
  execute_process(COMMAND "${LIMO_UDEVADM}" verify --help RESULT_VARIABLE udevadm_verify_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(udevadm_verify_rc EQUAL 0)
    add_test(NAME udev_rules_udevadm_verify
             COMMAND "${LIMO_UDEVADM}" verify --resolve-names=never
                     "${LIMO_PACKAGING_DIR}/60-limo-mapper.rules")
    set_tests_properties(udev_rules_udevadm_verify PROPERTIES LABELS "packaging")
  endif()
endif()

# The unit, by `systemd-analyze verify` (any warning fails) and the settings the daemon needs;
# and a unit with a misspelt key must be rejected.
find_program(LIMO_SYSTEMD_ANALYZE systemd-analyze)
if(LIMO_SYSTEMD_ANALYZE)
  add_test(NAME systemd_unit_verify
           COMMAND "${LIMO_PACKAGING_DIR}/check_unit" "${LIMO_PACKAGING_DIR}/limo-mapper.service"
                   "$<TARGET_FILE:limo-mapper>" "${CMAKE_BINARY_DIR}/test_tmp/unit_verify")
  add_test(NAME systemd_unit_verify_rejects_bad_key
           COMMAND "${LIMO_PACKAGING_DIR}/check_unit" "${LIMO_PACKAGING_DIR}/limo-mapper.service"
                   "$<TARGET_FILE:limo-mapper>" "${CMAKE_BINARY_DIR}/test_tmp/unit_verify_bad"
                   --inject "WatchdogSecs=10s")
  set_tests_properties(systemd_unit_verify_rejects_bad_key PROPERTIES
                       PASS_REGULAR_EXPRESSION "Unknown key 'WatchdogSecs'")
  set_tests_properties(systemd_unit_verify systemd_unit_verify_rejects_bad_key PROPERTIES
                       LABELS "packaging")
endif()

# The maintainer scripts through install, upgrade, remove and purge, against logging
# stand-ins for adduser, systemctl, deb-systemd-helper and udevadm.
add_test(NAME debian_maintainer_scripts
         COMMAND "${LIMO_PACKAGING_DIR}/check_maintainer_scripts" "${PROJECT_SOURCE_DIR}"
                 "${CMAKE_BINARY_DIR}/test_tmp/maintainer_scripts")
set_tests_properties(debian_maintainer_scripts PROPERTIES LABELS "packaging")

# The Debian package end to end (cpack into a temporary folder, then dpkg-deb).
add_test(NAME debian_package
         COMMAND "${LIMO_PACKAGING_DIR}/check_package" "${CMAKE_BINARY_DIR}" "${PROJECT_SOURCE_DIR}"
                 "${CMAKE_BINARY_DIR}/test_tmp/package")
set_tests_properties(debian_package PROPERTIES LABELS "package" TIMEOUT 300
                     RESOURCE_LOCK limo_cpack)
