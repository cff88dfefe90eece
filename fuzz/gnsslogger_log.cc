// GnssLogger text logs (client/logs/gnsslogger_log.h) through
// GnssLoggerReader, the pre-scan of line kinds and file reading included.
// The first byte picks strict mode and prefer_uncalibrated.
#include <variant>

#include "client/logs/gnsslogger_log.h"
#include "core/nmea/nmea.h"
#include "fuzz_check.h"
#include "record_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  seamnav::logs::GnssLoggerReaderOptions options;
  options.strict = (data[0] & 1) != 0;
  options.prefer_uncalibrated = (data[0] & 2) == 0;
  options.max_warnings = 4;
  const auto& path = seamnav::fuzz::WriteScratch("gnsslogger", data + 1, size - 1);
  auto reader = seamnav::logs::GnssLoggerReader::Open(path, options);
  FUZZ_CHECK(reader.ok());
  int64_t records = 0;
  bool nmea = false, fix = false;
  seamnav::logs::GnssLoggerRecord record;
  for (;;) {
    auto more = reader->Next(&record);
    if (!more.ok()) {
      FUZZ_CHECK(options.strict);
      break;
    }
    if (!*more) break;
    ++records;
    std::visit(
        [&](const auto& r) {
          using T = std::decay_t<decltype(r)>;
          if constexpr (std::is_same_v<T, seamnav::logs::NmeaRecord>) {
            nmea = true;
            FUZZ_CHECK(!r.sentence.empty());
          } else {
            if constexpr (std::is_same_v<T, seamnav::core::GnssFix>) fix = true;
            seamnav::fuzz::CheckSample(r);
          }
        },
        record);
  }
  const auto& stats = reader->stats();
  const auto& streams = reader->streams();
  FUZZ_CHECK(stats.records == records);
  // NMEA lines are records only in logs without GPS Fix lines, never both.
  FUZZ_CHECK(!(nmea && fix));
  FUZZ_CHECK(!nmea || !streams.gps_fixes);
  FUZZ_CHECK(stats.lines <= static_cast<int64_t>(size));
  FUZZ_CHECK(stats.records + stats.comments + stats.blank_lines + stats.malformed_lines <=
             stats.lines);
  FUZZ_CHECK(reader->warnings().size() <= options.max_warnings);
  return 0;
}
