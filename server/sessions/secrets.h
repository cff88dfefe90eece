// Secrets and their hashes: random identifiers and secrets from the kernel's
// CSPRNG, SHA-256, and a comparison that takes the same time wherever two
// hashes differ. Shared by the session ids, resume secrets and API keys.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace seamnav::server {

// `bytes` random bytes from getrandom (never blocks once the pool is
// initialised, which it is long before a server starts), as 2 * bytes hex
// digits. Throws std::runtime_error if the kernel refuses.
std::string RandomHex(size_t bytes);
// The 32-byte SHA-256 digest of `text`.
std::string Sha256(std::string_view text);
// Whether SHA-256(presented) is `stored_sha256`, in constant time.
bool SecretMatches(std::string_view presented, const std::string& stored_sha256);

}  // namespace seamnav::server
