#include "server/metrics.h"

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>

#include <cstdint>
#include <exception>
#include <limits>
#include <vector>

namespace seamnav::server {

namespace {

// A Prometheus histogram sample from per-bucket (not cumulative) counts and
// the buckets' upper bounds (one bound fewer than counts: the last is +Inf).
template <typename Count>
prometheus::ClientMetric HistogramSample(Count&& count_of, size_t buckets, const double* bounds,
                                         double sum) {
  prometheus::ClientMetric m;
  uint64_t cumulative = 0;
  for (size_t b = 0; b < buckets; ++b) {
    cumulative += count_of(b);
    prometheus::ClientMetric::Bucket bucket;
    bucket.cumulative_count = cumulative;
    bucket.upper_bound = b + 1 < buckets ? bounds[b] : std::numeric_limits<double>::infinity();
    m.histogram.bucket.push_back(bucket);
  }
  m.histogram.sample_count = cumulative;
  m.histogram.sample_sum = sum;
  return m;
}

}  // namespace

// Reads the counters at scrape time.
class ServiceCollectable final : public prometheus::Collectable {
 public:
  ServiceCollectable(SessionManager* sessions, storage::Store* store, const CallMetrics* calls)
      : sessions_(sessions), store_(store), calls_(calls) {}

  std::vector<prometheus::MetricFamily> Collect() const override {
    std::vector<prometheus::MetricFamily> out;
    const ServiceCounters& c = sessions_->counters();
    // One unlabelled sample of a counter or a gauge.
    auto single = [&](prometheus::MetricType type, const char* name, const char* help,
                      double value) {
      prometheus::MetricFamily f{name, help, type, {}};
      prometheus::ClientMetric m;
      (type == prometheus::MetricType::Counter ? m.counter.value : m.gauge.value) = value;
      f.metric.push_back(std::move(m));
      out.push_back(std::move(f));
    };
    auto counter = [&](const char* name, const char* help, double value) {
      single(prometheus::MetricType::Counter, name, help, value);
    };
    auto gauge = [&](const char* name, const char* help, double value) {
      single(prometheus::MetricType::Gauge, name, help, value);
    };
    auto histogram = [&](const char* name, const char* help, const LatencyHistogram& h) {
      prometheus::MetricFamily f{name, help, prometheus::MetricType::Histogram, {}};
      f.metric.push_back(HistogramSample([&](size_t b) { return h.count(b); },
                                         LatencyHistogram::kBuckets, LatencyHistogram::kBoundsS,
                                         h.sum_s()));
      out.push_back(std::move(f));
    };
    gauge("seamnav_sessions_live", "Sessions with their navigator in memory",
          sessions_->live_sessions());
    counter("seamnav_streams_total", "Navigate streams started", c.streams.load());
    counter("seamnav_sessions_opened_total", "Sessions opened", c.sessions_opened.load());
    counter("seamnav_sessions_resumed_total", "Sessions resumed from memory",
            c.sessions_resumed.load());
    counter("seamnav_sessions_rebuilt_total", "Sessions rebuilt from their stored batches",
            c.sessions_rebuilt.load());
    counter("seamnav_sessions_evicted_total", "Sessions closed after the idle timeout",
            c.sessions_evicted.load());
    counter("seamnav_sessions_expired_total",
            "Stored sessions deleted by the retention (--retention-days)",
            c.sessions_expired.load());
    counter("seamnav_lease_refusals_total",
            "Resumes refused because another live replica holds the session",
            c.lease_refusals.load());
    counter("seamnav_leases_lost_total",
            "Sessions taken over by another replica while live here (a write was fenced off)",
            c.leases_lost.load());
    counter("seamnav_snapshots_saved_total", "Session state snapshots queued for storage",
            c.snapshots_saved.load());
    counter("seamnav_snapshot_restores_total", "Rebuilds that started from a stored snapshot",
            c.snapshot_restores.load());
    counter("seamnav_rebuild_batches_total", "Stored batches run again by rebuilds",
            c.replayed_batches.load());
    counter("seamnav_batches_total", "Batches applied and stored", c.batches.load());
    counter("seamnav_batches_duplicate_total", "Batches answered as duplicates",
            c.duplicates.load());
    counter("seamnav_batches_refused_total",
            "Batches refused in their update's problem (limits, gaps, ended walks)",
            c.refused_batches.load());
    counter("seamnav_quota_rate_refusals_total",
            "Batches refused by the batches-per-second quota of their tenant or key",
            c.rate_refusals.load());
    counter("seamnav_quota_storage_refusals_total",
            "Batches and session opens refused by the storage quota of their tenant or key",
            c.storage_refusals.load());
    counter("seamnav_samples_total", "Sensor samples applied to navigators", c.samples.load());
    counter("seamnav_samples_dropped_total",
            "Samples dropped (not finite, impossible, going back in time)",
            c.dropped_samples.load());
    counter("seamnav_track_points_total", "Track points produced", c.points.load());
    counter("seamnav_storage_errors_total", "Batches whose write failed", c.storage_errors.load());
    histogram("seamnav_batch_navigate_seconds", "Time to decode and navigate one batch",
              c.navigate);
    histogram("seamnav_batch_commit_seconds",
              "Time from a batch's write being queued to its commit (its answer follows)",
              c.commit);
    const storage::StoreStats st = store_->stats();
    counter("seamnav_store_transactions_total", "Committed write transactions",
            static_cast<double>(st.transactions));
    counter("seamnav_store_ops_total", "Write operations committed",
            static_cast<double>(st.ops_ok));
    counter("seamnav_store_ops_failed_total", "Write operations that failed",
            static_cast<double>(st.ops_failed));
    gauge("seamnav_store_queue_depth", "Write operations waiting for the writer",
          static_cast<double>(st.queued));
    gauge("seamnav_pool_queue_depth", "Tasks waiting for the navigation pool",
          static_cast<double>(sessions_->pool().queued()));
    if (calls_ != nullptr) CollectCalls(&out);
    return out;
  }

 private:
  void CollectCalls(std::vector<prometheus::MetricFamily>* out) const {
    prometheus::MetricFamily started{"grpc_server_call_started_total",
                                     "Calls started, by method (gRPC A66 grpc.server.call.started)",
                                     prometheus::MetricType::Counter,
                                     {}};
    for (const auto& [method, n] : calls_->Started()) {
      prometheus::ClientMetric m;
      m.label.push_back({"grpc_method", method});
      m.counter.value = static_cast<double>(n);
      started.metric.push_back(std::move(m));
    }
    out->push_back(std::move(started));
    prometheus::MetricFamily duration{"grpc_server_call_duration_seconds",
                                      "Call duration until the status is sent, by method and "
                                      "status (A66 grpc.server.call.duration)",
                                      prometheus::MetricType::Histogram,
                                      {}};
    prometheus::MetricFamily sent{
        "grpc_server_call_sent_total_compressed_message_size_bytes",
        "Bytes of the messages a call sent (uncompressed: the server does not compress), by "
        "method and status (A66 grpc.server.call.sent_total_compressed_message_size)",
        prometheus::MetricType::Histogram,
        {}};
    auto histogram = [](const auto& counts, const auto& bounds, double sum,
                        const CallMetrics::Finished& f) {
      prometheus::ClientMetric m =
          HistogramSample([&](size_t b) { return counts[b]; }, counts.size(), bounds.data(), sum);
      m.label.push_back({"grpc_method", f.method});
      m.label.push_back({"grpc_status", f.status});
      return m;
    };
    for (const CallMetrics::Finished& f : calls_->FinishedCalls()) {
      duration.metric.push_back(
          histogram(f.duration_buckets, CallMetrics::kDurationBoundsS, f.duration_sum_s, f));
      sent.metric.push_back(
          histogram(f.size_buckets, CallMetrics::kSizeBoundsBytes, f.size_sum_bytes, f));
    }
    out->push_back(std::move(duration));
    out->push_back(std::move(sent));
  }

  SessionManager* sessions_;
  storage::Store* store_;
  const CallMetrics* calls_;
};

core::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(const std::string& address,
                                                                        SessionManager* sessions,
                                                                        storage::Store* store,
                                                                        const CallMetrics* calls) {
  std::unique_ptr<MetricsEndpoint> endpoint(new MetricsEndpoint());
  try {
    endpoint->exposer_ = std::make_unique<prometheus::Exposer>(address, 1);
  } catch (const std::exception& e) {
    return core::FailedPrecondition("metrics: cannot listen on " + address + ": " + e.what());
  }
  const auto ports = endpoint->exposer_->GetListeningPorts();
  if (ports.empty()) return core::FailedPrecondition("metrics: cannot listen on " + address);
  endpoint->port_ = ports.front();
  endpoint->collectable_ = std::make_shared<ServiceCollectable>(sessions, store, calls);
  endpoint->exposer_->RegisterCollectable(endpoint->collectable_);
  return endpoint;
}

MetricsEndpoint::~MetricsEndpoint() {
  exposer_.reset();  // stops serving before the collectable goes
}

}  // namespace seamnav::server
