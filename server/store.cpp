// Content-addressed volume store; see store.h.
#include "store.h"

#include <fcntl.h>
#include <unistd.h>

#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "error.h"
#include "sha256.h"
#include "volume.h"

namespace haze {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// Writes `bytes` to `file` and flushes them to the disk before returning.
void writeDurably(const fs::path& file, const std::string& bytes) {
  int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(ErrorCode::Internal, file.string(), "cannot create the file");
  std::size_t written = 0;
  while (written < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n <= 0) {
      ::close(fd);
      throw Error(ErrorCode::Internal, file.string(), "write failed (disk full?)");
    }
    written += std::size_t(n);
  }
  bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) throw Error(ErrorCode::Internal, file.string(), "fsync failed");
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

nlohmann::json describeVolume(const fs::path& file) {
  Volume volume = loadVolume(file);
  nlohmann::json grids = nlohmann::json::array();
  nlohmann::json emissionGrids = nlohmann::json::array();  // what `emission.grid` may name
  for (const GridInfo& g : volume.grids) {
    grids.push_back({{"name", g.name}, {"type", g.type}, {"class", g.gridClass}, {"active_voxels", g.activeVoxels}});
    if ((g.type == "float" || g.type == "double") && g.gridClass != "level set") emissionGrids.push_back(g.name);
  }
  nlohmann::json bounds = nullptr;
  if (!volume.empty()) {
    auto [lo, hi] = volume.worldBounds();
    bounds = {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}};
  }
  return {{"grid", volume.gridName},
          {"grids", grids},
          {"emission_grids", emissionGrids},
          {"world_bounds", bounds},
          {"dims", {volume.dims.x, volume.dims.y, volume.dims.z}},
          {"active_voxels", volume.activeVoxels},
          {"warnings", volume.warnings}};
}

bool VolumeStore::isValidId(const std::string& id) {
  if (id.size() != 64) return false;
  for (char c : id)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

VolumeStore::VolumeStore(fs::path dataDir) : dir_(std::move(dataDir)) {
  for (const char* sub : {"volumes", "tmp", "corrupt"}) fs::create_directories(dir_ / sub);
  // Interrupted writes. Other servers may share this folder and be writing now, so only what
  // is older than any upload takes is removed.
  const auto staleBefore = fs::file_time_type::clock::now() - kStaleTemporary;
  for (const auto& entry : fs::directory_iterator(dir_ / "tmp")) {
    std::error_code ignored;
    if (entry.last_write_time(ignored) < staleBefore) fs::remove_all(entry.path(), ignored);
  }
  for (const auto& entry : fs::directory_iterator(dir_ / "volumes")) {
    const fs::path file = entry.path();
    if (file.extension() != ".vdb") continue;
    const std::string id = file.stem().string();
    std::string why;
    StoredVolume volume{id, 0, nullptr};
    std::string bytes = readFile(file);
    if (!isValidId(id) || sha256Hex(bytes) != id) {
      why = "its content does not match its name";
    } else {
      try {
        fs::path sidecar = fs::path(file).replace_extension(".json");
        volume.description = fs::exists(sidecar) ? nlohmann::json::parse(readFile(sidecar)) : describeVolume(file);
        volume.bytes = bytes.size();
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

std::pair<StoredVolume, bool> VolumeStore::put(const std::string& body) {
  const std::string id = sha256Hex(body);
  if (auto existing = find(id)) return {*existing, false};
  // Two servers sharing the folder may store the same bytes at once: each writes its own
  // temporary files, and the renames put identical content in place, whichever comes last.
  const fs::path tmp = dir_ / "tmp" / (id + "." + uniqueSuffix() + ".vdb");
  StoredVolume volume{id, body.size(), nullptr};
  try {
    writeDurably(tmp, body);
    volume.description = describeVolume(tmp);  // refuses what cannot be rendered
  } catch (const Error& e) {
    fs::remove(tmp);
    // The loader names the temporary file; the client knows it as its upload.
    std::string message = e.what();
    if (message.rfind(tmp.string() + ": ", 0) == 0) message = message.substr(tmp.string().size() + 2);
    throw Error(e.code(), "body", message);
  }
  const fs::path sidecarTmp = fs::path(tmp).replace_extension(".json");
  writeDurably(sidecarTmp, volume.description.dump());
  // The sidecar first: a volume file in place always has its description.
  fs::rename(sidecarTmp, dir_ / "volumes" / (id + ".json"));
  fs::rename(tmp, path(id));
  syncDirectory(dir_ / "volumes");
  std::lock_guard lock(mutex_);
  volumes_[id] = volume;
  return {volume, true};
}

std::optional<StoredVolume> VolumeStore::find(const std::string& id) const {
  if (!isValidId(id)) return std::nullopt;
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
  if (!isValidId(id)) return false;
  std::lock_guard lock(mutex_);
  volumes_.erase(id);
  bool removed = fs::remove(path(id));
  fs::remove(dir_ / "volumes" / (id + ".json"));
  syncDirectory(dir_ / "volumes");
  return removed;
}

fs::path VolumeStore::path(const std::string& id) const { return dir_ / "volumes" / (id + ".vdb"); }

}  // namespace haze
