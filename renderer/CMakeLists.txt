haze_embed(embedded_shaders Shaders
  ${PROJECT_SOURCE_DIR}/shaders/common.glsl
  ${PROJECT_SOURCE_DIR}/shaders/levels.glsl
  ${PROJECT_SOURCE_DIR}/shaders/slices.glsl
  ${PROJECT_SOURCE_DIR}/shaders/light_march.comp
  ${PROJECT_SOURCE_DIR}/shaders/light_map.comp
  ${PROJECT_SOURCE_DIR}/shaders/shadow_map.comp
  ${PROJECT_SOURCE_DIR}/shaders/camera.comp
  ${PROJECT_SOURCE_DIR}/shaders/left_out.comp)

add_library(haze_renderer STATIC
  egl_context.cpp gl.cpp volume.cpp level_of_detail.cpp scene.cpp image.cpp image_metrics.cpp blackbody.cpp
  renderer.cpp passes.cpp volume_upload.cpp brick_atlas.cpp light_map.cpp camera_pass.cpp
  ${embedded_shaders})
target_include_directories(haze_renderer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_renderer
  PUBLIC glm::glm nlohmann_json::nlohmann_json
  PRIVATE haze_options OpenGL::OpenGL OpenGL::EGL OpenVDB::openvdb OpenEXR::OpenEXR PNG::PNG)

