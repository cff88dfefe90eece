// A stored batch as the server reads it back (wire::UnpackBatch): the input
// as the bytes of a raw_batches row, packed or a plain serialized batch.
// Corrupt input is refused as DATA_LOSS; what loads packs again and unpacks
// to the same batch with its series values as the decoder reads them
// (QuantiseBatch), so a stored batch always replays as it was applied.
#include <string>

#include "fuzz_check.h"
#include "proto/wire/batch_pack.h"

namespace wire = seamnav::wire;
namespace core = seamnav::core;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  seamnav::v1::SensorBatch batch;
  const core::Status s = wire::UnpackBatch(bytes, &batch);
  if (!s.ok()) {
    FUZZ_CHECK(s.code() == core::StatusCode::kDataLoss);
    return 0;
  }
  const std::string packed = wire::PackBatch(batch);
  FUZZ_CHECK(wire::IsPackedBatch(packed));
  seamnav::v1::SensorBatch back;
  FUZZ_CHECK(wire::UnpackBatch(packed, &back).ok());
  wire::QuantiseBatch(&batch);
  std::string expected, got;
  FUZZ_CHECK(batch.SerializeToString(&expected));
  FUZZ_CHECK(back.SerializeToString(&got));
  FUZZ_CHECK(expected == got);
  FUZZ_CHECK(wire::PackBatch(back) == packed);
  return 0;
}
