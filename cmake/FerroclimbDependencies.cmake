# Every third-party dependency of ferroclimb, from Debian 12 packages (scripts/setup installs them).
# Included by the top-level CMakeLists.txt and by the installed package config.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 QUIET CONFIG)
# Debian 12: VTK (pulled in by PCL) links MPI::MPI_C without finding MPI itself.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.12 REQUIRED COMPONENTS common io features segmentation)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
find_package(CGAL REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(mujoco REQUIRED)
find_package(Threads REQUIRED)

# Interface targets wrapping the packages that export only variables. They are created once, by the build, and
# installed into the export set (as ferroclimb::third_party_*), so the installed config does not create them again.
if(FERROCLIMB_BUILDING)
  add_library(ferroclimb_third_party_pcl INTERFACE)
  target_include_directories(ferroclimb_third_party_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
  target_link_libraries(ferroclimb_third_party_pcl INTERFACE ${PCL_LIBRARIES})
  target_compile_definitions(ferroclimb_third_party_pcl INTERFACE ${PCL_DEFINITIONS})
  # OMPL 1.5.2 has no imported target and a broken pkg-config file (see NOTES.md).
  add_library(ferroclimb_third_party_ompl INTERFACE)
  target_include_directories(ferroclimb_third_party_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(ferroclimb_third_party_ompl INTERFACE ${OMPL_LIBRARIES})
  add_library(ferroclimb_third_party_octomap INTERFACE)
  target_include_directories(ferroclimb_third_party_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(ferroclimb_third_party_octomap INTERFACE ${OCTOMAP_LIBRARIES})
  foreach(t pcl ompl octomap)
    set_target_properties(ferroclimb_third_party_${t} PROPERTIES EXPORT_NAME third_party_${t})
    install(TARGETS ferroclimb_third_party_${t} EXPORT ferroclimbTargets)
  endforeach()
endif()
