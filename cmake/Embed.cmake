# Embeds files into a generated C++ source at build time, so nothing reads them at run time.
#   haze_embed(OUT_VAR Shaders file...)  GLSL as raw string literals: haze::shaderSource(name)
#                                        (EmbedShadersScript.cmake; renderer/gl.h)
#   haze_embed(OUT_VAR Files file...)    any bytes as arrays: haze::embeddedFile(name), the web
#                                        page (EmbedFilesScript.cmake; server/web_assets.h)
# OUT_VAR names the generated source, to add to a target.
function(haze_embed out_var kind)
  string(TOLOWER ${kind} lower)
  set(generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_${lower}.cpp)
  set(script ${PROJECT_SOURCE_DIR}/cmake/Embed${kind}Script.cmake)
  string(REPLACE ";" "|" inputs "${ARGN}")
  add_custom_command(
    OUTPUT ${generated}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${generated} "-DINPUTS=${inputs}" -P ${script}
    DEPENDS ${ARGN} ${script}
    COMMENT "Embedding ${lower}"
    VERBATIM)
  set(${out_var} ${generated} PARENT_SCOPE)
endfunction()
