# `cmake --install build --prefix P` and `cpack -G DEB`: the two programs, the libraries with
# their public headers, the spec data the programs read at run time (share/feri/spec, found
# from the installed program: render/data_paths.cpp), a CMake package (find_package(feri) gives
# feri::fap, feri::render and feri::model) and a pkg-config file for the FAP library.
# One file, so the subdirectories keep only their build rules.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(feri_libraries fap feri_render feri_model)
set_target_properties(fap PROPERTIES OUTPUT_NAME feri-fap EXPORT_NAME fap)
set_target_properties(feri_render PROPERTIES OUTPUT_NAME feri-render EXPORT_NAME render)
set_target_properties(feri_warnings PROPERTIES EXPORT_NAME warnings)
get_target_property(model_type feri_model TYPE)
if(model_type STREQUAL "STATIC_LIBRARY")
  set_target_properties(feri_model PROPERTIES OUTPUT_NAME feri-model)
endif()
set_target_properties(feri_model PROPERTIES EXPORT_NAME model)
# The headers are found from the source tree when building, from include/ when installed.
foreach(t IN LISTS feri_libraries)
  set_property(TARGET ${t} PROPERTY INTERFACE_INCLUDE_DIRECTORIES
    "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
endforeach()

if(TARGET feri AND TARGET feri-media)
  install(TARGETS feri feri-media RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(TARGETS ${feri_libraries} feri_warnings EXPORT feri-targets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${PROJECT_SOURCE_DIR}/fap/fap.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fap)
foreach(dir render feri)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${dir}
    FILES_MATCHING PATTERN "*.h")
endforeach()
install(FILES ${PROJECT_SOURCE_DIR}/spec/face-mesh-template.json DESTINATION ${CMAKE_INSTALL_DATADIR}/feri/spec)

set(cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/feri)
install(EXPORT feri-targets NAMESPACE feri:: DESTINATION ${cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/feri-config.cmake.in
  ${PROJECT_BINARY_DIR}/feri-config.cmake INSTALL_DESTINATION ${cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/feri-config-version.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/feri-config.cmake ${PROJECT_BINARY_DIR}/feri-config-version.cmake
  DESTINATION ${cmake_dir})
# Relative to the .pc file, so the install can move (--prefix at install time, the .deb).
file(RELATIVE_PATH pc_to_prefix /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(${PROJECT_SOURCE_DIR}/cmake/feri-fap.pc.in ${PROJECT_BINARY_DIR}/feri-fap.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/feri-fap.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# The Debian package: dpkg-shlibdeps finds the shared libraries the programs use; the data
# they read from Debian's locations at run time comes on top.
set(CPACK_PACKAGE_NAME feri)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "MPEG-4 facial animation: FAP files to photo-real video and back")
set(CPACK_PACKAGE_CONTACT "feri maintainers <feri@localhost>")
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libdlib-data, python-matplotlib-data")
set(CPACK_PACKAGE_INSTALL_DIRECTORY feri)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
