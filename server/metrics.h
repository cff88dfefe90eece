// Prometheus metrics over HTTP (`--metrics-listen HOST:PORT`, GET /metrics),
// with prometheus-cpp: the session layer's counters and latency histograms
// and the store's write statistics, read at each scrape (nothing is added
// to the batch path beyond the atomics the counters already are), and the
// per-method call metrics (call_metrics.h) when given.
#pragma once

#include <memory>
#include <string>

#include "core/status.h"
#include "server/call_metrics.h"
#include "server/sessions/session_manager.h"
#include "server/storage/store.h"

namespace prometheus {
class Exposer;
}

namespace seamnav::server {

class MetricsEndpoint {
 public:
  // Serves /metrics on `address` ("127.0.0.1:9464"; port 0 picks one).
  // FAILED_PRECONDITION when the address cannot be bound.
  static core::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(const std::string& address,
                                                                SessionManager* sessions,
                                                                storage::Store* store,
                                                                const CallMetrics* calls = nullptr);
  ~MetricsEndpoint();
  int port() const { return port_; }

 private:
  MetricsEndpoint() = default;
  std::shared_ptr<class ServiceCollectable> collectable_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
};

}  // namespace seamnav::server
