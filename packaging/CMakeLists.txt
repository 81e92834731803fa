# Installation (cmake --install, laid out as Debian expects with CMAKE_INSTALL_PREFIX=/usr) and the Debian
# package (cpack -G DEB; scripts/package). The programs find their share files at <bin>/../share/tribo
# (common/data_dir.hpp), so an extracted package runs from wherever it lies.
include(GNUInstallDirs)

set(TRIBO_PROGRAMS tribo tribo-controller tribo-plant-sim tribo-drive-bridge tribo-virtual-drive tribo-monitor tribo-sim
                   tribo-pingpong)
install(TARGETS ${TRIBO_PROGRAMS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Installed stripped as Debian strips its release binaries (dh_strip): no debug information and no .comment or
# .note section (CPack's own strip keeps both).
install(CODE "
  foreach(program ${TRIBO_PROGRAMS})
    set(file \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/\${program}\")
    execute_process(COMMAND \"${CMAKE_STRIP}\" --remove-section=.comment --remove-section=.note --strip-unneeded
                            \"\${file}\" RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
      message(FATAL_ERROR \"strip of \${file} failed\")
    endif()
  endforeach()")
install(FILES ${CMAKE_SOURCE_DIR}/config/qos.xml ${CMAKE_SOURCE_DIR}/config/qos-shm.xml
              ${CMAKE_SOURCE_DIR}/config/qos-datasharing.xml ${CMAKE_SOURCE_DIR}/config/paper.yaml
              ${CMAKE_SOURCE_DIR}/config/ballscrew.yaml ${CMAKE_SOURCE_DIR}/config/drive.yaml
              ${CMAKE_SOURCE_DIR}/config/paper-lugre.yaml ${CMAKE_SOURCE_DIR}/config/ballscrew-lugre.yaml
              ${CMAKE_SOURCE_DIR}/config/controller-robust.yaml ${CMAKE_SOURCE_DIR}/config/xy-circle.yaml
              ${CMAKE_SOURCE_DIR}/config/controller-feedforward.yaml ${CMAKE_SOURCE_DIR}/config/ballscrew-two-mass.yaml
              ${CMAKE_SOURCE_DIR}/config/foxglove-layout.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tribo)
# /etc when the prefix is /usr (GNUInstallDirs); these are the package's conffiles (debian/conffiles).
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/etc/tribo.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/tribo)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/etc/default-tribo DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/default
        RENAME tribo)

# The units, with this installation's paths (generated at configure time into the build tree).
set(TRIBO_UNITS tribo-plant-sim tribo-drive-bridge tribo-controller tribo-controller-standby tribo-monitor)
set(TRIBO_UNIT_DIR ${CMAKE_CURRENT_BINARY_DIR}/systemd CACHE INTERNAL "the generated systemd units")
foreach(unit ${TRIBO_UNITS})
  configure_file(systemd/${unit}.service.in ${TRIBO_UNIT_DIR}/${unit}.service @ONLY)
  install(FILES ${TRIBO_UNIT_DIR}/${unit}.service DESTINATION lib/systemd/system)
endforeach()
install(FILES debian/sysusers.conf DESTINATION lib/sysusers.d RENAME tribo.conf)
install(FILES debian/tmpfiles.conf DESTINATION lib/tmpfiles.d RENAME tribo.conf)

# Manual pages from each program's --help (help2man), compressed as policy asks.
set(TRIBO_MAN_tribo "operate tribo: start the loop, enable, configure, calibrate, report, bench, keys")
set(TRIBO_MAN_tribo-controller "PD, friction observer and compensation at the rate of the plant, over DDS")
set(TRIBO_MAN_tribo-plant-sim "the ballscrew table emulator on its own 1 kHz clock, over DDS")
set(TRIBO_MAN_tribo-drive-bridge "a CiA 402 servo drive as the plant of tribo")
set(TRIBO_MAN_tribo-virtual-drive "a CiA 402 servo drive emulated over UDP, for bringing up the bridge")
set(TRIBO_MAN_tribo-monitor "record every controller cycle and report how the observer converges")
set(TRIBO_MAN_tribo-sim "the offline twin: control core and table model on a virtual clock")
set(TRIBO_MAN_tribo-pingpong "bare Fast DDS round trip, the reference of tribo bench latency")
set(TRIBO_MANPAGES)
foreach(program ${TRIBO_PROGRAMS})
  set(page ${CMAKE_CURRENT_BINARY_DIR}/man/${program}.1.gz)
  add_custom_command(OUTPUT ${page}
                     COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
                     COMMAND sh -c "help2man -N --no-info --version-string=${PROJECT_VERSION} -n '${TRIBO_MAN_${program}}' '$<TARGET_FILE:${program}>' | gzip -9n > '${page}'"
                     DEPENDS ${program} VERBATIM)
  list(APPEND TRIBO_MANPAGES ${page})
endforeach()
add_custom_target(tribo_manpages ALL DEPENDS ${TRIBO_MANPAGES})
install(FILES ${TRIBO_MANPAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

# Debian's documentation files: the copyright, and the changelog compressed as policy asks (gzip -9n).
set(TRIBO_CHANGELOG_GZ ${CMAKE_CURRENT_BINARY_DIR}/changelog.gz)
add_custom_command(OUTPUT ${TRIBO_CHANGELOG_GZ}
                   COMMAND gzip -9n -c ${CMAKE_CURRENT_SOURCE_DIR}/debian/changelog > ${TRIBO_CHANGELOG_GZ}
                   DEPENDS debian/changelog VERBATIM)
add_custom_target(tribo_changelog ALL DEPENDS ${TRIBO_CHANGELOG_GZ})
install(FILES debian/copyright ${TRIBO_CHANGELOG_GZ} ${CMAKE_SOURCE_DIR}/README.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME tribo)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "tribo developers <maintainers@users.noreply.tribo.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time compensation of position-dependent friction on ballscrew tables")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "tribo runs a PD controller with a friction observer and compensation\n(Huang, Chen and Chen) at 1 kHz as a SCHED_FIFO process over DDS (Fast DDS),\nbeside a plant process that emulates the table or bridges to a CiA 402 servo\ndrive, and a monitor that records the observer's convergence. Each runs as a\nsystemd service with readiness and watchdog notifications.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "gnuplot-nox, openssl")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "rt-tests, cyclonedds-tools, stress-ng")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_SOURCE_DIR}/debian/conffiles
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/postinst
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/prerm ${CMAKE_CURRENT_SOURCE_DIR}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
