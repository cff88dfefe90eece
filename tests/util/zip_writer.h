// A ZIP archive made in memory for tests (stored or deflated entries), with
// knobs to break it: what the readers of IMDF archives must refuse.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <zlib.h>

namespace seamnav::testing {

struct ZipWriterEntry {
  std::string name;
  std::string content;
  bool deflate = true;
  // Breakage: a CRC off by one, a declared size other than the content's
  // (0: the real one), a compression method, the encryption flag.
  bool bad_crc = false;
  uint32_t declared_size = 0;
  uint16_t method = 0xffff;  // 0xffff: 0 or 8 as deflate says
  bool encrypted = false;
};

inline void PutU16(std::string* out, uint32_t v) {
  out->push_back(static_cast<char>(v & 0xff));
  out->push_back(static_cast<char>((v >> 8) & 0xff));
}
inline void PutU32(std::string* out, uint32_t v) {
  PutU16(out, v & 0xffff);
  PutU16(out, v >> 16);
}

inline std::string RawDeflate(const std::string& in) {
  z_stream z{};
  deflateInit2(&z, Z_BEST_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, static_cast<uLong>(in.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

inline std::string MakeZip(const std::vector<ZipWriterEntry>& entries) {
  std::string out, central;
  for (const auto& e : entries) {
    const std::string data = e.deflate ? RawDeflate(e.content) : e.content;
    uint32_t crc = static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(e.content.data()),
                                               static_cast<uInt>(e.content.size())));
    if (e.bad_crc) ++crc;
    const uint16_t method = e.method != 0xffff ? e.method : (e.deflate ? 8 : 0);
    const uint32_t size =
        e.declared_size != 0 ? e.declared_size : static_cast<uint32_t>(e.content.size());
    const uint16_t flags = e.encrypted ? 1 : 0;
    const uint32_t offset = static_cast<uint32_t>(out.size());
    PutU32(&out, 0x04034b50);
    PutU16(&out, 20);
    PutU16(&out, flags);
    PutU16(&out, method);
    PutU32(&out, 0);  // time, date
    PutU32(&out, crc);
    PutU32(&out, static_cast<uint32_t>(data.size()));
    PutU32(&out, size);
    PutU16(&out, static_cast<uint32_t>(e.name.size()));
    PutU16(&out, 0);
    out += e.name + data;
    PutU32(&central, 0x02014b50);
    PutU16(&central, 20);
    PutU16(&central, 20);
    PutU16(&central, flags);
    PutU16(&central, method);
    PutU32(&central, 0);
    PutU32(&central, crc);
    PutU32(&central, static_cast<uint32_t>(data.size()));
    PutU32(&central, size);
    PutU16(&central, static_cast<uint32_t>(e.name.size()));
    PutU16(&central, 0);
    PutU16(&central, 0);
    PutU16(&central, 0);
    PutU16(&central, 0);
    PutU32(&central, 0);
    PutU32(&central, offset);
    central += e.name;
  }
  const uint32_t dir_offset = static_cast<uint32_t>(out.size());
  out += central;
  PutU32(&out, 0x06054b50);
  PutU16(&out, 0);
  PutU16(&out, 0);
  PutU16(&out, static_cast<uint32_t>(entries.size()));
  PutU16(&out, static_cast<uint32_t>(entries.size()));
  PutU32(&out, static_cast<uint32_t>(central.size()));
  PutU32(&out, dir_offset);
  PutU16(&out, 0);
  return out;
}

}  // namespace seamnav::testing
