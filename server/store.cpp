// Content-addressed volume store; see store.h.
#include "store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "error.h"
#include "sha256.h"
#include "volume_id.h"

namespace haze {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// An upload's temporary file, locked (flock) for as long as its writer lives: a restart, or
// another server sharing the folder, removes the ones it can lock, whose writer is gone.
class TemporaryFile {
 public:
  explicit TemporaryFile(fs::path path) : path_(std::move(path)) {
    fd_ = lockedBeforeNamed(path_);
    if (fd_ < 0) {  // a file system without O_TMPFILE: named first, locked a moment later
      fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
      if (fd_ < 0 || ::flock(fd_, LOCK_EX) != 0) throw Error(ErrorCode::Internal, "", "cannot create a temporary file");
    }
  }
  ~TemporaryFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!kept_) {
      std::error_code ignored;
      fs::remove(path_, ignored);
    }
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  void write(const char* data, std::size_t length) {
    while (length > 0) {
      ssize_t n = ::write(fd_, data, length);
      if (n <= 0) throw Error(ErrorCode::Internal, "", "write failed (disk full?)");
      data += n;
      length -= std::size_t(n);
    }
  }
  void sync() {
    if (::fsync(fd_) != 0) throw Error(ErrorCode::Internal, "", "fsync failed");
  }
  // Renames it into place; the lock goes with the descriptor, closed by the destructor.
  void keepAs(const fs::path& target) {
    fs::rename(path_, target);
    kept_ = true;
  }
  const fs::path& path() const { return path_; }

 private:
  // The file created without a name (O_TMPFILE), locked, then linked as `path`, so that no
  // other server's scan of the folder ever finds it named and unlocked; -1 where the file
  // system cannot.
  static int lockedBeforeNamed(const fs::path& path) {
    int fd = ::open(path.parent_path().c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0644);
    if (fd < 0) return -1;
    const std::string self = "/proc/self/fd/" + std::to_string(fd);
    if (::flock(fd, LOCK_EX) != 0 || ::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, path.c_str(), AT_SYMLINK_FOLLOW) != 0) {
      ::close(fd);
      return -1;
    }
    return fd;
  }

  fs::path path_;
  int fd_ = -1;
  bool kept_ = false;
};

// True when nobody holds the lock of `file`, i.e. its writer is gone.
bool abandoned(const fs::path& file) {
  int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);
  return free;
}

void syncDirectory(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

std::string uniqueSuffix() {
  static std::mt19937_64 random{std::random_device{}()};
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  return std::to_string(::getpid()) + "-" + std::to_string(random());
}

}  // namespace

VolumeStore::VolumeStore(fs::path dataDir, fs::path inspector, InspectLimits limits)
    : dir_(std::move(dataDir)), inspector_(std::move(inspector)), limits_(limits) {
  for (const char* sub : {"volumes", "tmp", "corrupt"}) fs::create_directories(dir_ / sub);
  // Interrupted uploads: their writer's lock is gone. Other servers may share this folder and
  // be writing now; their files stay locked.
  for (const auto& entry : fs::directory_iterator(dir_ / "tmp")) {
    std::error_code ignored;
    if (abandoned(entry.path())) fs::remove_all(entry.path(), ignored);
  }
  for (const auto& entry : fs::directory_iterator(dir_ / "volumes")) {
    const fs::path file = entry.path();
    if (file.extension() != ".vdb") continue;
    const std::string id = file.stem().string();
    std::string why;
    StoredVolume volume{id, 0, nullptr};
    if (!isVolumeId(id) || sha256FileHex(file) != id) {
      why = "its content does not match its name";
    } else {
      try {
        fs::path sidecar = fs::path(file).replace_extension(".json");
        volume.description = fs::exists(sidecar) ? nlohmann::json::parse(readFile(sidecar))
                                                 : inspectVolume(inspector_, file, limits_);
        volume.bytes = fs::file_size(file);
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    if (!why.empty()) {
      std::cerr << "haze-server: moving " << file << " aside to corrupt/: " << why << "\n";
      fs::rename(file, dir_ / "corrupt" / (file.filename().string() + "." + uniqueSuffix()));
      fs::remove(fs::path(file).replace_extension(".json"));
      continue;
    }
    volumes_[id] = volume;
  }
}

std::pair<StoredVolume, bool> VolumeStore::put(const std::string& bytes) {
  return put([&](const ChunkSink& sink) { return sink(bytes.data(), bytes.size()); }, bytes.size());
}

std::pair<StoredVolume, bool> VolumeStore::put(const ChunkSource& source, std::uint64_t maxBytes) {
  // Two servers sharing the folder may store the same bytes at once: each writes its own
  // temporary files, and the renames put identical content in place, whichever comes last.
  TemporaryFile tmp(dir_ / "tmp" / ("upload." + uniqueSuffix() + ".vdb"));
  Sha256 hash;
  std::uint64_t size = 0;
  bool tooLarge = false;
  const bool received = source([&](const char* data, std::size_t length) {
    size += length;
    if (size > maxBytes) return !(tooLarge = true);
    hash.update(std::string_view(data, length));
    tmp.write(data, length);
    return true;
  });
  if (tooLarge)
    throw Error(ErrorCode::VolumeTooLarge, "body", "uploads are at most " + std::to_string(maxBytes >> 20) + " MiB");
  if (!received) throw Error(ErrorCode::InvalidVolume, "body", "the upload ended before its last byte");
  if (size == 0) throw Error(ErrorCode::InvalidVolume, "body", "the body must hold the .vdb file's bytes");
  const std::string id = hash.hex();
  if (auto existing = find(id)) return {*existing, false};
  tmp.sync();
  StoredVolume volume{id, size, nullptr};
  try {
    volume.description = inspectVolume(inspector_, tmp.path(), limits_);  // refuses what cannot be rendered
  } catch (const Error& e) {
    throw Error(e.code(), "body", e.message());  // the client knows the file as its upload
  }
  TemporaryFile sidecar(fs::path(tmp.path()).replace_extension(".json"));
  const std::string description = volume.description.dump();
  sidecar.write(description.data(), description.size());
  sidecar.sync();
  // The sidecar first: a volume file in place always has its description.
  sidecar.keepAs(dir_ / "volumes" / (id + ".json"));
  tmp.keepAs(path(id));
  syncDirectory(dir_ / "volumes");
  std::lock_guard lock(mutex_);
  volumes_[id] = volume;
  return {volume, true};
}

std::optional<StoredVolume> VolumeStore::find(const std::string& id) const {
  if (!isVolumeId(id)) return std::nullopt;
  std::lock_guard lock(mutex_);
  std::error_code error;
  const std::uint64_t bytes = fs::file_size(path(id), error);
  if (error) {  // never stored, or deleted (possibly by another server sharing the folder)
    volumes_.erase(id);
    return std::nullopt;
  }
  auto it = volumes_.find(id);
  if (it != volumes_.end()) return it->second;
  // Stored by another server: its sidecar was renamed into place before the volume file.
  try {
    StoredVolume volume{id, bytes, nlohmann::json::parse(readFile(dir_ / "volumes" / (id + ".json")))};
    return volumes_[id] = volume;
  } catch (const std::exception& e) {
    std::cerr << "haze-server: volume " << id << " has no readable description: " << e.what() << "\n";
    return std::nullopt;
  }
}

std::vector<StoredVolume> VolumeStore::list() const {
  std::vector<StoredVolume> out;
  for (const auto& entry : fs::directory_iterator(dir_ / "volumes"))
    if (entry.path().extension() == ".vdb")
      if (auto volume = find(entry.path().stem().string())) out.push_back(*volume);
  return out;
}

bool VolumeStore::remove(const std::string& id) {
  if (!isVolumeId(id)) return false;
  std::lock_guard lock(mutex_);
  volumes_.erase(id);
  bool removed = fs::remove(path(id));
  fs::remove(dir_ / "volumes" / (id + ".json"));
  syncDirectory(dir_ / "volumes");
  return removed;
}

fs::path VolumeStore::path(const std::string& id) const { return dir_ / "volumes" / (id + ".vdb"); }

}  // namespace haze
