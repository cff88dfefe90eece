// Quotas per tenant and key (server/sessions/quotas.h) with the clock given.
#include "server/sessions/quotas.h"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <optional>
#include <string>

namespace seamnav::server {
namespace {

using std::chrono::milliseconds;
const Quotas::Clock::time_point kT0 = Quotas::Clock::time_point() + std::chrono::hours(1);

TEST(Quotas, AKeysBucketHoldsThirtySecondsOfBatchesAndRefillsAtItsRate) {
  QuotaOptions options;
  options.max_batches_per_s_per_key = 2;
  Quotas quotas(options);
  for (int i = 0; i < 60; ++i) {
    ASSERT_FALSE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0)) << i;
  }
  auto refused = quotas.AdmitBatch("acme", "k1", std::nullopt, kT0);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status.code(), core::StatusCode::kResourceExhausted);
  EXPECT_EQ(refused->status.message(),
            "key k1 sends more than 2 batches per second (the limit per key); send it again in "
            "500 ms");
  EXPECT_EQ(refused->retry_after, milliseconds(500));
  // Another key, and no key at all, are not held back.
  EXPECT_FALSE(quotas.AdmitBatch("acme", "k2", std::nullopt, kT0));
  EXPECT_FALSE(quotas.AdmitBatch("acme", "", std::nullopt, kT0));
  // Half a second later one more; then 200 ms to wait for the next.
  EXPECT_TRUE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0 + milliseconds(499)));
  EXPECT_FALSE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0 + milliseconds(500)));
  refused = quotas.AdmitBatch("acme", "k1", std::nullopt, kT0 + milliseconds(800));
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->retry_after, milliseconds(200));
  // A steady 2 per second goes on for ever; a clock that steps back gives nothing.
  for (int i = 1; i <= 100; ++i) {
    EXPECT_FALSE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0 + milliseconds(500 + 500 * i)))
        << i;
  }
  EXPECT_TRUE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0));
  // An hour idle fills the bucket to its thirty seconds, no more.
  const auto later = kT0 + milliseconds(500 + 500 * 100) + std::chrono::hours(1);
  for (int i = 0; i < 60; ++i) {
    ASSERT_FALSE(quotas.AdmitBatch("acme", "k1", std::nullopt, later)) << i;
  }
  EXPECT_TRUE(quotas.AdmitBatch("acme", "k1", std::nullopt, later));
}

TEST(Quotas, ARefusedBatchTakesNoTokenFromTheOtherBucket) {
  QuotaOptions options;
  options.max_batches_per_s_per_tenant = 2;  // 60
  options.max_batches_per_s_per_key = 1;     // 30
  Quotas quotas(options);
  for (int i = 0; i < 30; ++i) ASSERT_FALSE(quotas.AdmitBatch("acme", "k1", std::nullopt, kT0));
  for (int i = 0; i < 5; ++i) {
    auto refused = quotas.AdmitBatch("acme", "k1", std::nullopt, kT0);
    ASSERT_TRUE(refused);
    EXPECT_NE(refused->status.message().find("key k1"), std::string::npos);
  }
  // The tenant's 30 left are all k2's.
  for (int i = 0; i < 30; ++i)
    ASSERT_FALSE(quotas.AdmitBatch("acme", "k2", std::nullopt, kT0)) << i;
  auto refused = quotas.AdmitBatch("acme", "k2", std::nullopt, kT0);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status.message(),
            "tenant acme sends more than 2 batches per second (the limit per tenant); send it "
            "again in 500 ms");
  EXPECT_FALSE(quotas.AdmitBatch("other", "k3", std::nullopt, kT0));
}

TEST(Quotas, StorageUsageFromTheStorePlusWhatIsCommittedRefusesOpensAndBatches) {
  QuotaOptions options;
  options.max_stored_bytes_per_tenant = 10'000;
  options.max_stored_bytes_per_key = 4'000;
  Quotas quotas(options);
  quotas.SetUsage({{"acme", "k1", 3'000}, {"acme", std::nullopt, 5'000}, {"other", "k9", 100}});
  EXPECT_EQ(quotas.tenant_bytes("acme"), 8'000);
  EXPECT_EQ(quotas.key_bytes("k1"), 3'000);
  EXPECT_FALSE(quotas.AdmitSession("acme", std::string("k1")));
  EXPECT_FALSE(quotas.AdmitBatch("acme", "k1", std::string("k1"), kT0));
  quotas.AddStored("acme", std::string("k1"), 1'000);  // k1 at its 4,000
  auto refused = quotas.AdmitBatch("acme", "k1", std::string("k1"), kT0);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status.code(), core::StatusCode::kResourceExhausted);
  EXPECT_EQ(refused->status.message(),
            "key k1 stores 4000 bytes (the storage quota per key, 4000); delete sessions to make "
            "room");
  EXPECT_EQ(refused->retry_after, milliseconds(0));  // not transient
  EXPECT_TRUE(quotas.AdmitSession("acme", std::string("k1")));
  // The tenant's own sessions (no device key) still fit, until the tenant is full.
  EXPECT_FALSE(quotas.AdmitBatch("acme", "admin", std::nullopt, kT0));
  quotas.AddStored("acme", std::nullopt, 1'000);
  refused = quotas.AdmitBatch("acme", "admin", std::nullopt, kT0);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status.message(),
            "tenant acme stores 10000 bytes (the storage quota per tenant, 10000); delete "
            "sessions to make room");
  EXPECT_TRUE(quotas.AdmitSession("acme", std::nullopt));
  EXPECT_FALSE(quotas.AdmitSession("other", std::string("k9")));
  // A refresh after deletions gives the room back.
  quotas.SetUsage({{"acme", "k1", 10}});
  EXPECT_FALSE(quotas.AdmitBatch("acme", "k1", std::string("k1"), kT0));
  EXPECT_EQ(quotas.tenant_bytes("acme"), 10);
}

TEST(Quotas, OptionsAreChecked) {
  QuotaOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.max_batches_per_s_per_key = -1;
  EXPECT_EQ(o.Validate().message(), "max_batches_per_s_per_key must be in [0, 1e6] (0: no limit)");
  o = {};
  o.max_batches_per_s_per_tenant = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(o.Validate().message(),
            "max_batches_per_s_per_tenant must be in [0, 1e6] (0: no limit)");
  o = {};
  o.max_stored_bytes_per_key = -5;
  EXPECT_EQ(o.Validate().message(), "max_stored_bytes_per_key must be >= 0 (0: no limit)");
}

}  // namespace
}  // namespace seamnav::server
