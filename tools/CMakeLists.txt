# haze-render: a scene file rendered locally, no server (docs/SCENE.md).
add_executable(haze-render haze_render.cpp)
target_link_libraries(haze-render PRIVATE haze_renderer haze_command_line haze_options)
