// ILC 2.0 path files (client/logs/ilc_log.h) through ParseIlcLog, its entry
// point for text in memory. The first byte picks skip_malformed.
#include <cmath>

#include "client/logs/ilc_log.h"
#include "fuzz_check.h"
#include "record_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  seamnav::logs::IlcReadOptions options;
  options.skip_malformed = (data[0] & 1) != 0;
  options.max_warnings = 4;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  auto log = seamnav::logs::ParseIlcLog(text, options);
  if (!log.ok()) {
    FUZZ_CHECK(!options.skip_malformed);
    return 0;
  }
  const auto& s = log->stats;
  const size_t records = log->accel.size() + log->gyro.size() + log->mag.size() +
                         log->mag_uncalibrated.size() + log->rotation_vector.size() +
                         log->waypoints.size() + log->wifi.size();
  FUZZ_CHECK(static_cast<int64_t>(records) == s.records);
  FUZZ_CHECK(s.records + s.comments + s.unknown_lines + s.malformed_lines <= s.lines);
  FUZZ_CHECK(s.lines <= static_cast<int64_t>(size));
  FUZZ_CHECK(log->warnings.size() <= options.max_warnings);
  FUZZ_CHECK(options.skip_malformed || s.malformed_lines == 0);
  for (const auto& a : log->accel) seamnav::fuzz::CheckSample(a);
  for (const auto& g : log->gyro) seamnav::fuzz::CheckSample(g);
  for (const auto& m : log->mag) {
    seamnav::fuzz::CheckSample(m);
    FUZZ_CHECK(!m.bias_uT);
  }
  for (const auto& m : log->mag_uncalibrated) {
    seamnav::fuzz::CheckSample(m);
    FUZZ_CHECK(m.bias_uT.has_value());
  }
  for (const auto& r : log->rotation_vector) FUZZ_CHECK(r.xyz.allFinite());
  for (const auto& w : log->waypoints) FUZZ_CHECK(std::isfinite(w.x_m) && std::isfinite(w.y_m));
  for (const auto& w : log->wifi) FUZZ_CHECK(std::isfinite(w.rssi_dbm));
  return 0;
}
