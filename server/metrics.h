// Prometheus counters of the service: requests by route and status, render latency, time per
// pass, and what the render thread and the store report.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "render_service.h"

namespace haze {

class Metrics {
 public:
  void request(const std::string& route, int status);
  void render(double totalMs, const PassTimes& times);
  // The Prometheus text exposition format (version 0.0.4).
  std::string text(const RenderStats& render, std::size_t storedVolumes, std::uint64_t storedBytes) const;

 private:
  static constexpr double kBucketsMs[] = {10, 25, 50, 100, 250, 500, 1000, 2500, 5000, 10000, 30000};
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, std::uint64_t> requests_;
  std::vector<std::uint64_t> buckets_ = std::vector<std::uint64_t>(std::size(kBucketsMs), 0);
  std::uint64_t renders_ = 0;
  double renderMsSum_ = 0;
  std::map<std::string, std::pair<std::uint64_t, double>> passes_;  // count, seconds
};

}  // namespace haze
