# Kokkos: a user's own install first (Kokkos_ROOT, 3.4 or 4.x); otherwise scripts/bootstrap_kokkos.sh
# builds one into the build tree (the Kokkos 4.6.01 release tarball where it can be had, else Kokkos
# 3.4.01 from Debian's trilinos 13.2.0 source package) and that is used.
# No version in the call: Kokkos' package version file accepts only its own major version, so
# `find_package(Kokkos 3.4)` would turn a user's 4.x away. The minimum is checked below instead.
find_package(Kokkos CONFIG QUIET)
if(Kokkos_FOUND AND Kokkos_VERSION VERSION_LESS 3.4)
  message(FATAL_ERROR "polydem needs Kokkos >= 3.4; found ${Kokkos_VERSION} at ${Kokkos_DIR}")
endif()
if(NOT Kokkos_FOUND)
  if(POLYDEM_BACKEND STREQUAL "cuda")
    message(FATAL_ERROR "POLYDEM_BACKEND=cuda but no Kokkos found at ${POLYDEM_KOKKOS_PREFIX}")
  endif()
  message(STATUS "polydem: no Kokkos install found; building one (${POLYDEM_BACKEND}) "
                 "into ${POLYDEM_KOKKOS_PREFIX}")
  execute_process(COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bootstrap_kokkos.sh
                          ${POLYDEM_BACKEND} ${POLYDEM_KOKKOS_PREFIX} RESULT_VARIABLE _kk_rc)
  if(NOT _kk_rc EQUAL 0)
    message(FATAL_ERROR "building Kokkos (scripts/bootstrap_kokkos.sh) failed")
  endif()
  find_package(Kokkos CONFIG REQUIRED PATHS ${POLYDEM_KOKKOS_PREFIX} NO_DEFAULT_PATH)
endif()
message(STATUS "polydem: Kokkos ${Kokkos_VERSION} from ${Kokkos_DIR}")
