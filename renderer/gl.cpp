// GL object deleters, creation helpers and the shader builder; see gl.h.
#include "gl.h"

#include <cstdio>
#include <regex>
#include <string>

#include "error.h"

namespace haze {

void deleteTexture(GLuint name) { glDeleteTextures(1, &name); }
void deleteBuffer(GLuint name) { glDeleteBuffers(1, &name); }
void deleteProgram(GLuint name) { glDeleteProgram(name); }

Texture createTexture(GLenum target) {
  GLuint name = 0;
  glCreateTextures(target, 1, &name);
  return Texture(name);
}

Buffer createBuffer(GLsizeiptr bytes, const void* data, GLbitfield flags) {
  GLuint name = 0;
  glCreateBuffers(1, &name);
  glNamedBufferStorage(name, bytes, data, flags);
  return Buffer(name);
}

void checkGl(const char* what) {
  GLenum status = glGetError();
  if (status != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04X", unsigned(status));
    throw Error(ErrorCode::Internal, "", std::string("OpenGL error ") + code + " in " + what);
  }
}

namespace {

// Resolves `#include "file"` lines against the embedded shaders (one level is enough here).
std::string expandIncludes(std::string_view file) {
  std::string source(shaderSource(file));
  static const std::regex include(R"(#include\s+"([^"]+)\"[^\n]*)");
  std::string out;
  std::smatch match;
  std::string rest = source;
  while (std::regex_search(rest, match, include)) {
    out += match.prefix();
    out += "#line 1\n" + std::string(shaderSource(match[1].str())) + "\n#line 1\n";
    rest = match.suffix();
  }
  return out + rest;
}

}  // namespace

Program buildComputeProgram(std::string_view file, const std::string& defines) {
  std::string source = "#version 430 core\n" + defines + expandIncludes(file);
  GLuint shader = glCreateShader(GL_COMPUTE_SHADER);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  auto infoLog = [](GLuint object, bool isProgram) {
    GLint length = 0;
    isProgram ? glGetProgramiv(object, GL_INFO_LOG_LENGTH, &length) : glGetShaderiv(object, GL_INFO_LOG_LENGTH, &length);
    std::string log(length > 0 ? length : 1, '\0');
    isProgram ? glGetProgramInfoLog(object, length, nullptr, log.data())
              : glGetShaderInfoLog(object, length, nullptr, log.data());
    return log;
  };
  if (!ok) {
    std::string log = infoLog(shader, false);
    glDeleteShader(shader);
    throw Error(ErrorCode::Internal, std::string(file), "compute shader failed to compile:\n" + log);
  }
  Program program(glCreateProgram());
  glAttachShader(program.name(), shader);
  glLinkProgram(program.name());
  glDeleteShader(shader);
  glGetProgramiv(program.name(), GL_LINK_STATUS, &ok);
  if (!ok) throw Error(ErrorCode::Internal, std::string(file), "compute program failed to link:\n" + infoLog(program.name(), true));
  return program;
}

}  // namespace haze
