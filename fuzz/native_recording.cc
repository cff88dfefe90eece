// Native recordings (client/replay.h, `seamnav simulate --record`): one
// SensorBatch per line in proto3 JSON, read by ReadLogBatches as `seamnav
// replay --format native` does, and each batch decoded as the session engine
// would (wire::BatchDecoder).
#include "client/replay.h"
#include "fuzz_check.h"
#include "proto/wire/batch_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  seamnav::client::ReplayOptions options;
  options.format = seamnav::client::LogFormat::kNative;
  options.input = seamnav::fuzz::WriteScratch("native", data, size);
  seamnav::wire::BatchDecoder decoder;
  seamnav::wire::DecodedBatch decoded;
  uint64_t batches = 0;
  bool ended = false;
  auto summary = seamnav::client::ReadLogBatches(
      options, [&](seamnav::v1::SensorBatch batch) -> seamnav::core::Status {
        // Re-sequenced 1, 2, ...; only the last one ends the walk.
        FUZZ_CHECK(!ended);
        FUZZ_CHECK(batch.sequence() == ++batches);
        ended = batch.end_of_walk();
        if (decoder.Decode(batch, &decoded).ok()) {
          FUZZ_CHECK(decoded.samples.size() <= 20'000 + 600 + 2'000 + 32);
        }
        return seamnav::core::Status::Ok();
      });
  if (!summary.ok()) {
    // Only a recording without any batch is refused as a whole.
    FUZZ_CHECK(summary.status().code() == seamnav::core::StatusCode::kFailedPrecondition);
    FUZZ_CHECK(batches == 0);
    return 0;
  }
  FUZZ_CHECK(batches >= 1 && ended);
  FUZZ_CHECK(summary->batches == static_cast<int64_t>(batches));
  FUZZ_CHECK(summary->records == summary->batches);
  FUZZ_CHECK(summary->warnings.size() <= 20);
  return 0;
}
