// The render thread and its caches; see render_service.h.
#include "render_service.h"

#include <algorithm>
#include <iostream>
#include <set>

#include "error.h"

namespace haze {

RenderService::RenderService(const VolumeStore& store, std::size_t queueCapacity, std::uint64_t gpuVolumeBytes,
                             std::uint64_t afmCacheBytes)
    : store_(store), capacity_(queueCapacity), gpuVolumeBytes_(gpuVolumeBytes), afmCacheBytes_(afmCacheBytes),
      readyFuture_(ready_.get_future().share()), thread_([this] { run(); }) {}

RenderService::~RenderService() {
  stop();
  thread_.join();
}

void RenderService::stop() {
  std::lock_guard lock(mutex_);
  stopping_ = true;
  wake_.notify_all();
}

const GpuInfo& RenderService::gpu() const {
  readyFuture_.wait();
  if (startError_) throw *startError_;
  return gpu_;
}

std::optional<std::future<RenderResult>> RenderService::submit(Scene scene) {
  std::lock_guard lock(mutex_);
  if (stopping_ || queue_.size() >= capacity_) return std::nullopt;
  std::packaged_task<RenderResult()> task([this, scene = std::move(scene)] { return render(scene); });
  auto future = task.get_future();
  queue_.push_back(std::move(task));
  wake_.notify_one();
  return future;
}

RenderStats RenderService::stats() const {
  std::lock_guard lock(mutex_);
  RenderStats s = stats_;
  s.queueDepth = queue_.size();
  return s;
}

void RenderService::run() {
  try {
    context_ = std::make_unique<EglContext>();
    renderer_ = std::make_unique<Renderer>();
    gpu_ = context_->info();
  } catch (const Error& e) {
    startError_ = e;
  }
  ready_.set_value();
  while (true) {
    std::packaged_task<RenderResult()> task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping, and every queued job has run
      task = std::move(queue_.front());
      queue_.pop_front();
      stats_.inFlight = 1;
    }
    task();  // exceptions land in the job's future
    {
      std::lock_guard lock(mutex_);
      stats_.inFlight = 0;
    }
    if (renderer_) renderer_->clearErrors();  // a failed job leaves no GL error to the next
  }
  maps_.clear();
  volumes_.clear();
  renderer_.reset();
  context_.reset();
}

RenderService::Resident RenderService::residentVolumes(Scene& scene, PassTimes& times) {
  const std::string emissionGrid = scene.emission ? scene.emission->grid : "";
  const std::string key = scene.volume + "|" + scene.grid + "|" + emissionGrid;
  const std::string file = store_.path(scene.volume).string();
  std::optional<Volume> loaded;
  auto load = [&] {
    Stopwatch loadClock;
    try {
      loaded = loadVolume(file, scene.grid, kDefaultMaxVolumeBytes, emissionGrid);
    } catch (const Error& e) {
      // The client knows the file as its volume id, not as the server's path.
      std::string message = e.message();
      for (std::size_t at; (at = message.find(file)) != std::string::npos;) message.replace(at, file.size(), "volume " + scene.volume);
      throw Error(e.code(), e.subject() == file ? "volume" : e.subject(), message);
    }
    times.add("load", loadClock.ms());
    loaded = coarsenTo(std::move(*loaded), 0, gpuVolumeBytes_);  // the base level: the finest that fits
  };
  // The levels are chosen on level 0's box, which also frames a scene without a camera.
  auto shape = shapes_.find(key);
  if (shape == shapes_.end()) {
    load();
    shape = shapes_.emplace(key, Shape{shapeOf(*loaded), loaded->level}).first;
  }
  scene.camera = sceneCamera(scene, shape->second.box);
  const int base = shape->second.baseLevel;
  Resident resident;
  resident.plan = planLevels(shape->second.box, scene, base);
  const std::set<int>& needed = resident.plan.levels;

  std::set<int> missing;
  for (int level : needed) {
    auto it = std::find_if(volumes_.begin(), volumes_.end(),
                           [&](const ResidentVolume& r) { return r.key == key && r.volume.level == level; });
    if (it == volumes_.end()) missing.insert(level);
    else volumes_.splice(volumes_.begin(), volumes_, it);  // most recent first; list nodes never move
    if (it != volumes_.end()) resident.levels[level] = &it->volume;
  }
  if (!missing.empty()) {
    if (!loaded) load();
    Stopwatch lodClock;
    std::map<int, Volume> levels = coarsenLevels(std::move(*loaded), missing, gpuVolumeBytes_);
    if (*missing.rbegin() > 0) times.add("lod", lodClock.ms());
    Stopwatch uploadClock;
    for (const auto& [level, volume] : levels) {
      volumes_.push_front({key, renderer_->upload(volume)});
      resident.levels[level] = &volumes_.front().volume;
      std::lock_guard lock(mutex_);
      stats_.volumeLoads++;
      stats_.volumeBytes += volumes_.front().volume.bytes;
    }
    times.add("upload", uploadClock.ms());
  }
  // Over the budget, the least recently used volumes go, never those this render holds.
  std::lock_guard lock(mutex_);
  while (stats_.volumeBytes > gpuVolumeBytes_ && volumes_.size() > needed.size()) {
    stats_.volumeBytes -= volumes_.back().volume.bytes;
    stats_.volumeEvictions++;
    volumes_.pop_back();
  }
  return resident;
}

RenderResult RenderService::render(const Scene& requested) {
  if (!renderer_) throw *startError_;
  RenderResult result;
  Scene scene = requested;  // residentVolumes frames a scene without a camera
  const Resident resident = residentVolumes(scene, result.times);
  const GpuVolume& volume = *resident.levels.at(resident.plan.view);
  result.level = resident.plan.view;
  std::vector<const LightMap*> maps;
  result.afmCacheHit = true;
  renderer_->fitMaps(volume, scene);
  if (scene.method == Method::Afm) {
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
      if (scene.lights[i].dark()) {  // builds no map (Renderer::render leaves it out)
        maps.push_back(nullptr);
        continue;
      }
      // A map depends on its level's voxels.
      const GpuVolume& mapVolume = *resident.levels.at(resident.plan.maps[i]);
      const std::string key =
          lightMapKey(scene.volume + "|level " + std::to_string(resident.plan.maps[i]), scene, int(i), mapVolume);
      auto it = maps_.begin();
      while (it != maps_.end() && it->key != key) ++it;
      if (it == maps_.end()) {
        result.afmCacheHit = false;
        it = maps_.insert(maps_.begin(), {key, renderer_->buildLightMap(mapVolume, scene, int(i), result.times)});
      } else {
        maps_.splice(maps_.begin(), maps_, it);  // most recently used; list nodes never move
      }
      maps.push_back(&it->map);
    }
  }
  result.image = renderer_->render(volume, scene, maps, result.times);

  std::lock_guard lock(mutex_);
  if (readsLightMaps(scene)) (result.afmCacheHit ? stats_.afmHits : stats_.afmMisses)++;
  stats_.afmBytes = 0;
  for (const CachedMap& m : maps_) stats_.afmBytes += m.map.bytes;
  // Evict least recently used maps over budget, never the ones this render just used.
  while (stats_.afmBytes > afmCacheBytes_ && maps_.size() > scene.lights.size()) {
    stats_.afmBytes -= maps_.back().map.bytes;
    stats_.afmEvictions++;
    maps_.pop_back();
  }
  return result;
}

}  // namespace haze
