# Embeds GLSL files into a generated C++ source at build time, so nothing reads shader
# files at run time. haze_embed_shaders(OUT_VAR file...) produces shaders.cpp defining
# haze::shaderSource(name).
function(haze_embed_shaders out_var)
  set(generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
  string(REPLACE ";" "|" inputs "${ARGN}")
  add_custom_command(
    OUTPUT ${generated}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${generated} "-DINPUTS=${inputs}"
            -P ${PROJECT_SOURCE_DIR}/cmake/EmbedShadersScript.cmake
    DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/cmake/EmbedShadersScript.cmake
    COMMENT "Embedding shaders"
    VERBATIM)
  set(${out_var} ${generated} PARENT_SCOPE)
endfunction()
