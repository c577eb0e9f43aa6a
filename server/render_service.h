// The render thread: the only thread that touches GL. It owns the EGL context, the GPU-resident
// volumes (LRU under a byte budget) and the AFM cache (LRU under a byte budget), and takes
// jobs from a bounded queue.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "egl_context.h"
#include "error.h"
#include "level_of_detail.h"
#include "renderer.h"
#include "store.h"

namespace haze {

struct RenderResult {
  Image image;
  PassTimes times;
  bool afmCacheHit = false;  // every light map the scene needed was cached
  int level = 0;             // the volume's level of detail
};

struct RenderStats {
  std::uint64_t afmHits = 0, afmMisses = 0, afmEvictions = 0, afmBytes = 0;
  std::uint64_t volumeLoads = 0, volumeEvictions = 0, volumeBytes = 0;
  std::size_t queueDepth = 0;
  int inFlight = 0;  // renders running now (0 or 1: one render thread)
};

class RenderService {
 public:
  RenderService(const VolumeStore& store, std::size_t queueCapacity, std::uint64_t gpuVolumeBytes,
                std::uint64_t afmCacheBytes);
  ~RenderService();  // finishes the queued jobs, then stops the thread
  RenderService(const RenderService&) = delete;
  RenderService& operator=(const RenderService&) = delete;

  // Waits for the context. Throws Error(GpuUnavailable) when the thread could not make one.
  const GpuInfo& gpu() const;

  // Queues a render of `scene`, whose `volume` is a stored id; empty when the queue is full.
  std::optional<std::future<RenderResult>> submit(Scene scene);

  RenderStats stats() const;
  void stop();  // refuses new jobs; queued ones still run

 private:
  struct CachedMap {
    std::string key;
    LightMap map;
  };
  struct ResidentVolume {
    std::string key;
    GpuVolume volume;
  };

  void run();
  RenderResult render(const Scene& scene);
  // The scene's volume at the levels of detail its view and its light maps read
  // (level_of_detail.h), resident until the next call; gives a scene without a camera the
  // framing of level 0.
  struct Resident {
    LevelPlan plan;
    std::map<int, const GpuVolume*> levels;  // every level of the plan
  };
  Resident residentVolumes(Scene& scene, PassTimes& times);

  const VolumeStore& store_;
  const std::size_t capacity_;
  const std::uint64_t gpuVolumeBytes_, afmCacheBytes_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::packaged_task<RenderResult()>> queue_;
  bool stopping_ = false;

  std::promise<void> ready_;
  std::shared_future<void> readyFuture_;
  std::optional<Error> startError_;
  GpuInfo gpu_;

  // Render thread only.
  std::unique_ptr<EglContext> context_;
  std::unique_ptr<Renderer> renderer_;
  std::list<ResidentVolume> volumes_;  // most recent first; key: volume and grids, then the level
  struct Shape {
    VolumeShape box;  // level 0's
    int baseLevel;    // the finest level that fits the budget
  };
  std::map<std::string, Shape> shapes_;  // by volume and grids
  std::list<CachedMap> maps_;          // most recent first
  RenderStats stats_;                  // guarded by mutex_ when read from other threads

  std::thread thread_;
};

}  // namespace haze
