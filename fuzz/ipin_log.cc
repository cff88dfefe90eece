// IPIN GetSensorData logs (client/logs/ipin_log.h) through IpinReader, file
// reading included. The first byte picks strict or lenient mode.
#include <variant>

#include "client/logs/ipin_log.h"
#include "fuzz_check.h"
#include "record_checks.h"

namespace {

void CheckRecord(const seamnav::logs::LogRecord& record) {
  std::visit(
      [](const auto& r) {
        using T = std::decay_t<decltype(r)>;
        if constexpr (std::is_same_v<T, seamnav::logs::TruthPoint>) {
          FUZZ_CHECK(std::isfinite(r.lat_deg) && std::isfinite(r.lon_deg));
        } else if constexpr (std::is_same_v<T, seamnav::logs::WifiReading>) {
          FUZZ_CHECK(std::isfinite(r.rssi_dbm));
        } else {
          seamnav::fuzz::CheckSample(r);
        }
      },
      record);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  seamnav::logs::IpinReaderOptions options;
  options.strict = (data[0] & 1) != 0;
  options.max_warnings = 4;
  const auto& path = seamnav::fuzz::WriteScratch("ipin", data + 1, size - 1);
  auto reader = seamnav::logs::IpinReader::Open(path, options);
  FUZZ_CHECK(reader.ok());  // the file exists
  int64_t records = 0;
  seamnav::logs::LogRecord record;
  for (;;) {
    auto more = reader->Next(&record);
    if (!more.ok()) {
      FUZZ_CHECK(options.strict);  // lenient mode skips what it cannot read
      break;
    }
    if (!*more) break;
    CheckRecord(record);
    ++records;
  }
  const auto& stats = reader->stats();
  FUZZ_CHECK(stats.records == records);
  FUZZ_CHECK(stats.records + stats.comments + stats.unknown_lines + stats.malformed_lines <=
             stats.lines);
  FUZZ_CHECK(reader->warnings().size() <= options.max_warnings);
  // At most one line per byte (plus the last one without its newline).
  FUZZ_CHECK(stats.lines <= static_cast<int64_t>(size));
  return 0;
}
