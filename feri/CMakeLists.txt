# The wrinkle model (FERI) and tracking: performer video tracking, edge curves, masks,
# ratio images, PCA, SVR. One source file per algorithm; every *.cpp here is the library.
file(GLOB feri_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(feri_sources)
  add_library(feri_model STATIC ${feri_sources})
  target_include_directories(feri_model PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(feri_model PUBLIC feri_render fap PRIVATE feri_warnings)
else()
  add_library(feri_model INTERFACE)
  target_link_libraries(feri_model INTERFACE feri_render fap)
endif()
