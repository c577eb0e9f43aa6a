// Expected failures (bad input, bad file, no GPU) as one typed exception. Bugs are asserts.
#pragma once

#include <stdexcept>
#include <string>

namespace haze {

enum class ErrorCode {
  InvalidScene,     // a scene field is missing, of the wrong type or out of range
  InvalidVolume,    // the file is not a renderable volume
  NotOpenVdb,       // the file is not an OpenVDB file at all
  VolumeTooLarge,   // the dense volume exceeds the memory limit
  NotFound,         // a file or an object does not exist
  GpuUnavailable,   // no usable EGL/OpenGL
  Internal,         // GL failed in a way the input did not cause
};

inline const char* errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::InvalidScene: return "invalid_scene";
    case ErrorCode::InvalidVolume: return "invalid_volume";
    case ErrorCode::NotOpenVdb: return "not_openvdb";
    case ErrorCode::VolumeTooLarge: return "volume_too_large";
    case ErrorCode::NotFound: return "not_found";
    case ErrorCode::GpuUnavailable: return "gpu_unavailable";
    case ErrorCode::Internal: return "internal";
  }
  return "internal";
}

// `subject` is the scene field (e.g. "camera.fov_y_deg") or the file the error is about.
class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, std::string subject, std::string message)
      : std::runtime_error(subject.empty() ? message : subject + ": " + message),
        code_(code), subject_(std::move(subject)), message_(std::move(message)) {}

  ErrorCode code() const { return code_; }
  const std::string& subject() const { return subject_; }
  const std::string& message() const { return message_; }  // what() without the "subject: " prefix

 private:
  ErrorCode code_;
  std::string subject_;
  std::string message_;
};

}  // namespace haze
