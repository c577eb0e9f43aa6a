// The HTTP API (docs/API.md) on an httplib::Server: authentication, request bounds, the routes,
// and the one mapping of haze::Error codes to HTTP statuses.
#pragma once

#include <httplib.h>

#include "config.h"
#include "metrics.h"
#include "render_service.h"
#include "store.h"

namespace haze {

void addRoutes(httplib::Server& server, const ServerConfig& config, VolumeStore& store, RenderService& service,
               Metrics& metrics);

}  // namespace haze
