# haze-render: a scene file rendered locally, no server (docs/SCENE.md).
add_executable(haze-render haze_render.cpp)
target_link_libraries(haze-render PRIVATE haze_renderer haze_command_line haze_options)

# The procedural cloud bank (about 80 M active voxels), for the large-volume test and benchmark.
add_library(haze_cloud_bank STATIC cloud_bank.cpp)
target_include_directories(haze_cloud_bank PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_cloud_bank PUBLIC OpenVDB::openvdb glm::glm PRIVATE haze_options)
add_executable(haze-cloudbank haze_cloudbank.cpp)
target_link_libraries(haze-cloudbank PRIVATE haze_cloud_bank haze_command_line haze_options)
