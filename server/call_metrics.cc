#include "server/call_metrics.h"

#include "proto/grpc_status_name.h"

#include <algorithm>

namespace seamnav::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

template <size_t N>
size_t BucketOf(const std::array<double, N>& bounds, double v) {
  return static_cast<size_t>(std::lower_bound(bounds.begin(), bounds.end(), v) - bounds.begin());
}

class CallInterceptor final : public grpc::experimental::Interceptor {
 public:
  CallInterceptor(grpc::experimental::ServerRpcInfo* info, CallMetrics* metrics)
      : metrics_(metrics),
        method_(info->method() != nullptr ? info->method() : "unknown"),
        start_(std::chrono::steady_clock::now()) {
    metrics_->Start(method_);
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_MESSAGE)) {
      // Serialized here rather than later: the same bytes are then sent.
      if (const grpc::ByteBuffer* bytes = methods->GetSerializedSendMessage()) {
        sent_bytes_ += bytes->Length();
      }
    }
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS) &&
        !finished_) {
      finished_ = true;
      metrics_->Finish(method_, methods->GetSendStatus().error_code(),
                       std::chrono::steady_clock::now() - start_, sent_bytes_);
    }
    methods->Proceed();
  }

 private:
  CallMetrics* metrics_;
  std::string method_;
  std::chrono::steady_clock::time_point start_;
  uint64_t sent_bytes_ = 0;
  bool finished_ = false;
};

class CallInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit CallInterceptorFactory(CallMetrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new CallInterceptor(info, metrics_);
  }

 private:
  CallMetrics* metrics_;
};

}  // namespace

void CallMetrics::Start(const std::string& method) {
  std::lock_guard<std::mutex> lock(mu_);
  ++started_[method];
}

void CallMetrics::Finish(const std::string& method, grpc::StatusCode code,
                         std::chrono::nanoseconds duration, uint64_t sent_bytes) {
  const double s = std::chrono::duration<double>(duration).count();
  const double bytes = static_cast<double>(sent_bytes);
  std::lock_guard<std::mutex> lock(mu_);
  auto [it, fresh] = finished_.try_emplace({method, static_cast<int>(code)});
  Finished& f = it->second;
  if (fresh) {
    f.method = method;
    f.status = grpc_names::StatusCodeName(code);
  }
  ++f.count;
  ++f.duration_buckets[BucketOf(kDurationBoundsS, s)];
  f.duration_sum_s += s;
  ++f.size_buckets[BucketOf(kSizeBoundsBytes, bytes)];
  f.size_sum_bytes += bytes;
}

std::vector<std::pair<std::string, uint64_t>> CallMetrics::Started() const {
  std::lock_guard<std::mutex> lock(mu_);
  return {started_.begin(), started_.end()};
}

std::vector<CallMetrics::Finished> CallMetrics::FinishedCalls() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Finished> out;
  out.reserve(finished_.size());
  for (const auto& [key, f] : finished_) out.push_back(f);
  return out;
}

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> CallMetrics::Factory() {
  return std::make_unique<CallInterceptorFactory>(this);
}

}  // namespace seamnav::server
