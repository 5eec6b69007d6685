# CPack pre-build script for the Debian package: Debian's layout for what
# GNUInstallDirs puts under the prefix. The configuration file goes to
# /etc/wirefit (a conffile), and the systemd unit runs the packaged daemon
# with it.
set(root "${CPACK_TEMPORARY_INSTALL_DIRECTORY}")
if(EXISTS "${root}/usr/etc")
  file(MAKE_DIRECTORY "${root}/etc")
  file(RENAME "${root}/usr/etc/wirefit" "${root}/etc/wirefit")
  file(REMOVE_RECURSE "${root}/usr/etc")
endif()
set(unit "${root}/usr/lib/systemd/system/wirefit-server.service")
if(EXISTS "${unit}")
  file(READ "${unit}" text)
  string(REPLACE "/usr/local/bin/" "/usr/bin/" text "${text}")
  string(REPLACE "/usr/local/etc/" "/etc/" text "${text}")
  string(REPLACE "#   cmake --install build/release --prefix /usr/local\n#   install -m 644 deploy/wirefit-server.service /etc/systemd/system/\n"
                 "#   apt install ./wirefit_VERSION_ARCH.deb\n" text "${text}")
  file(WRITE "${unit}" "${text}")
endif()
