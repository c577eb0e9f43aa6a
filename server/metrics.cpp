// Prometheus text output; see metrics.h.
#include "metrics.h"

#include <sstream>

namespace haze {

void Metrics::request(const std::string& route, int status) {
  std::lock_guard lock(mutex_);
  requests_[{route, status}]++;
}

void Metrics::render(double totalMs, const PassTimes& times) {
  std::lock_guard lock(mutex_);
  renders_++;
  renderMsSum_ += totalMs;
  for (std::size_t i = 0; i < std::size(kBucketsMs); ++i)
    if (totalMs <= kBucketsMs[i]) buckets_[i]++;
  for (const auto& [name, ms] : times.ms) {
    // light_map_0, light_map_1, ... are one pass kind.
    std::string pass = name.substr(0, name.find_last_not_of("0123456789") + 1);
    if (!pass.empty() && pass.back() == '_') pass.pop_back();
    passes_[pass].first++;
    passes_[pass].second += ms / 1000;
  }
}

std::string Metrics::text(const RenderStats& r, std::size_t storedVolumes, std::uint64_t storedBytes) const {
  std::lock_guard lock(mutex_);
  std::ostringstream out;
  out << "# HELP haze_requests_total HTTP requests by route and status.\n# TYPE haze_requests_total counter\n";
  for (const auto& [key, n] : requests_)
    out << "haze_requests_total{route=\"" << key.first << "\",status=\"" << key.second << "\"} " << n << "\n";
  out << "# HELP haze_render_duration_seconds Render request latency, queue wait included.\n"
         "# TYPE haze_render_duration_seconds histogram\n";
  for (std::size_t i = 0; i < std::size(kBucketsMs); ++i)
    out << "haze_render_duration_seconds_bucket{le=\"" << kBucketsMs[i] / 1000 << "\"} " << buckets_[i] << "\n";
  out << "haze_render_duration_seconds_bucket{le=\"+Inf\"} " << renders_ << "\n"
      << "haze_render_duration_seconds_sum " << renderMsSum_ / 1000 << "\n"
      << "haze_render_duration_seconds_count " << renders_ << "\n";
  out << "# HELP haze_pass_seconds_total Time spent per render pass.\n# TYPE haze_pass_seconds_total counter\n";
  for (const auto& [pass, v] : passes_) out << "haze_pass_seconds_total{pass=\"" << pass << "\"} " << v.second << "\n";
  out << "# HELP haze_pass_runs_total Runs per render pass.\n# TYPE haze_pass_runs_total counter\n";
  for (const auto& [pass, v] : passes_) out << "haze_pass_runs_total{pass=\"" << pass << "\"} " << v.first << "\n";
  out << "# TYPE haze_afm_cache_hits_total counter\nhaze_afm_cache_hits_total " << r.afmHits << "\n"
      << "# TYPE haze_afm_cache_misses_total counter\nhaze_afm_cache_misses_total " << r.afmMisses << "\n"
      << "# TYPE haze_afm_cache_evictions_total counter\nhaze_afm_cache_evictions_total " << r.afmEvictions << "\n"
      << "# TYPE haze_afm_cache_bytes gauge\nhaze_afm_cache_bytes " << r.afmBytes << "\n"
      << "# TYPE haze_gpu_volume_bytes gauge\nhaze_gpu_volume_bytes " << r.volumeBytes << "\n"
      << "# TYPE haze_gpu_volume_loads_total counter\nhaze_gpu_volume_loads_total " << r.volumeLoads << "\n"
      << "# TYPE haze_gpu_volume_evictions_total counter\nhaze_gpu_volume_evictions_total " << r.volumeEvictions << "\n"
      << "# TYPE haze_queue_depth gauge\nhaze_queue_depth " << r.queueDepth << "\n"
      << "# TYPE haze_renders_in_flight gauge\nhaze_renders_in_flight " << r.inFlight << "\n"
      << "# TYPE haze_stored_volumes gauge\nhaze_stored_volumes " << storedVolumes << "\n"
      << "# TYPE haze_stored_volume_bytes gauge\nhaze_stored_volume_bytes " << storedBytes << "\n";
  return out.str();
}

}  // namespace haze
