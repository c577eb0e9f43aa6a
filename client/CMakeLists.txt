add_executable(haze haze.cpp)
target_link_libraries(haze PRIVATE haze_common haze_command_line haze_options PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
