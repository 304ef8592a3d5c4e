#include "io/checkpoint/zip_archive.h"

#include <array>
#include <cstring>
#include <limits>

#include "io/base/check.h"

namespace igev::ckpt::internal {
namespace {

constexpr uint32_t kLocalHeaderSignature = 0x04034b50;
constexpr uint32_t kCentralHeaderSignature = 0x02014b50;
constexpr uint32_t kEndSignature = 0x06054b50;
constexpr uint32_t kZip64EndSignature = 0x06064b50;
constexpr uint32_t kZip64LocatorSignature = 0x07064b50;
constexpr size_t kLocalHeaderSize = 30;
constexpr size_t kCentralHeaderSize = 46;
constexpr size_t kEndSize = 22;
constexpr size_t kZip64EndSize = 56;
constexpr size_t kZip64LocatorSize = 20;
constexpr size_t kAlignment = 64;  // PyTorchStreamWriter's kFieldAlignment

uint16_t Get16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t Get32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
uint64_t Get64(const uint8_t* p) { return Get32(p) | (static_cast<uint64_t>(Get32(p + 4)) << 32); }

void Put16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v));
  out.push_back(static_cast<uint8_t>(v >> 8));
}
void Put32(std::vector<uint8_t>& out, uint32_t v) {
  Put16(out, static_cast<uint16_t>(v));
  Put16(out, static_cast<uint16_t>(v >> 16));
}

// Slicing-by-4 tables: the weight files are tens of MB and every entry is CRC-checked on read.
struct CrcTables {
  std::array<std::array<uint32_t, 256>, 4> t{};
  CrcTables() {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (int s = 1; s < 4; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
    }
  }
};

}  // namespace

uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc) {
  static const CrcTables tables;
  const auto& t = tables.t;
  uint32_t c = ~crc;
  while (size >= 4) {
    c ^= Get32(data);
    c = t[3][c & 0xFF] ^ t[2][(c >> 8) & 0xFF] ^ t[1][(c >> 16) & 0xFF] ^ t[0][c >> 24];
    data += 4;
    size -= 4;
  }
  while (size-- > 0) c = t[0][(c ^ *data++) & 0xFF] ^ (c >> 8);
  return ~c;
}

ZipReader::ZipReader(const uint8_t* data, size_t size, std::string source)
    : data_(data), size_(size), source_(std::move(source)) {
  // The end record is the last 22 bytes plus an optional comment of up to 65535 bytes: scan back
  // for a signature whose comment length reaches exactly the end of the file.
  if (size_ < kEndSize) {
    THROW_DATA_ERROR(source_) << "not a zip archive: file of " << size_ << " bytes is too short (truncated?)";
  }
  size_t end_pos = std::numeric_limits<size_t>::max();
  const size_t scan_begin = size_ > kEndSize + 65535 ? size_ - kEndSize - 65535 : 0;
  for (size_t pos = size_ - kEndSize + 1; pos-- > scan_begin;) {
    if (Get32(data_ + pos) == kEndSignature && pos + kEndSize + Get16(data_ + pos + 20) == size_) {
      end_pos = pos;
      break;
    }
  }
  if (end_pos == std::numeric_limits<size_t>::max()) {
    if (Get32(data_) == kLocalHeaderSignature) {
      THROW_DATA_ERROR(source_) << "zip archive truncated or corrupt: no end-of-central-directory record";
    }
    if (data_[0] == 0x80) {
      THROW_DATA_ERROR(source_) << "not a zip archive: this looks like the legacy (pre-1.6) torch.save format, "
                                  "which is not supported; re-save it with torch.save in PyTorch >= 1.6";
    }
    THROW_DATA_ERROR(source_) << "not a zip archive (no end-of-central-directory record)";
  }
  const uint8_t* end = data_ + end_pos;
  uint64_t num_entries = Get16(end + 10);
  uint64_t cd_size = Get32(end + 12);
  uint64_t cd_offset = Get32(end + 16);
  if (Get16(end + 4) != 0 || Get16(end + 6) != 0) {
    THROW_DATA_ERROR(source_) << "multi-disk zip archives are not supported";
  }
  const bool needs_zip64 = num_entries == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu;
  if (end_pos >= kZip64LocatorSize && Get32(end - kZip64LocatorSize) == kZip64LocatorSignature) {
    const uint64_t z64_offset = Get64(end - kZip64LocatorSize + 8);
    if (z64_offset > end_pos - kZip64LocatorSize || end_pos - kZip64LocatorSize - z64_offset < kZip64EndSize ||
        Get32(data_ + z64_offset) != kZip64EndSignature) {
      THROW_DATA_ERROR(source_) << "corrupt zip64 end-of-central-directory locator";
    }
    const uint8_t* z64 = data_ + z64_offset;
    num_entries = Get64(z64 + 32);
    cd_size = Get64(z64 + 40);
    cd_offset = Get64(z64 + 48);
    end_pos = z64_offset;  // the central directory ends where the zip64 record starts
  } else if (needs_zip64) {
    THROW_DATA_ERROR(source_) << "zip64 archive without a zip64 end-of-central-directory locator";
  }
  if (cd_offset > end_pos || cd_size > end_pos - cd_offset) {
    THROW_DATA_ERROR(source_) << "central directory (offset " << cd_offset << ", " << cd_size
                              << " bytes) lies outside the file (truncated?)";
  }
  // Each central header is at least 46 bytes: bound the count before reserving anything.
  if (num_entries > cd_size / kCentralHeaderSize) {
    THROW_DATA_ERROR(source_) << "central directory claims " << num_entries << " entries in " << cd_size
                              << " bytes";
  }
  central_directory_offset_ = cd_offset;
  entries_.reserve(static_cast<size_t>(num_entries));
  size_t pos = static_cast<size_t>(cd_offset);
  const size_t cd_end = static_cast<size_t>(cd_offset + cd_size);
  for (uint64_t i = 0; i < num_entries; ++i) {
    if (cd_end - pos < kCentralHeaderSize || Get32(data_ + pos) != kCentralHeaderSignature) {
      THROW_DATA_ERROR(source_) << "corrupt central directory at entry " << i << " (offset " << pos << ")";
    }
    const uint8_t* h = data_ + pos;
    ZipEntry e;
    e.method = Get16(h + 10);
    e.crc32 = Get32(h + 16);
    e.compressed_size = Get32(h + 20);
    e.uncompressed_size = Get32(h + 24);
    const size_t name_len = Get16(h + 28);
    const size_t extra_len = Get16(h + 30);
    const size_t comment_len = Get16(h + 32);
    e.local_header_offset = Get32(h + 42);
    if (cd_end - pos - kCentralHeaderSize < name_len + extra_len + comment_len) {
      THROW_DATA_ERROR(source_) << "corrupt central directory at entry " << i << ": name/extra overrun";
    }
    e.name.assign(reinterpret_cast<const char*>(h + kCentralHeaderSize), name_len);
    // Zip64 extended information: the 64-bit values present are those whose 32-bit field is all ones.
    const uint8_t* extra = h + kCentralHeaderSize + name_len;
    for (size_t x = 0; x + 4 <= extra_len;) {
      const uint16_t id = Get16(extra + x);
      const size_t len = Get16(extra + x + 2);
      if (x + 4 + len > extra_len) break;
      if (id == 0x0001) {
        const uint8_t* f = extra + x + 4;
        size_t avail = len;
        auto take = [&](uint64_t& field) {
          if (avail < 8) THROW_DATA_ERROR(source_) << "entry " << e.name << ": short zip64 extra field";
          field = Get64(f);
          f += 8;
          avail -= 8;
        };
        if (e.uncompressed_size == 0xFFFFFFFFu) take(e.uncompressed_size);
        if (e.compressed_size == 0xFFFFFFFFu) take(e.compressed_size);
        if (e.local_header_offset == 0xFFFFFFFFu) take(e.local_header_offset);
      }
      x += 4 + len;
    }
    entries_.push_back(std::move(e));
    pos += kCentralHeaderSize + name_len + extra_len + comment_len;
  }
}

int ZipReader::Find(const std::string& name) const {
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

ZipReader::Span ZipReader::EntryData(int index, bool check_crc) const {
  THROW_CHECK(index >= 0 && static_cast<size_t>(index) < entries_.size());
  const ZipEntry& e = entries_[index];
  if (e.method != 0) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "' is compressed (method " << e.method
                              << (e.method == 8 ? ", deflate" : "")
                              << "); only STORED entries are supported, as torch.save writes them";
  }
  if (e.compressed_size != e.uncompressed_size) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "' is STORED but its sizes differ ("
                              << e.compressed_size << " vs " << e.uncompressed_size << ")";
  }
  const uint64_t off = e.local_header_offset;
  if (off > central_directory_offset_ || central_directory_offset_ - off < kLocalHeaderSize ||
      Get32(data_ + off) != kLocalHeaderSignature) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "': bad local header at offset " << off;
  }
  const uint8_t* h = data_ + off;
  const size_t name_len = Get16(h + 26);
  const size_t extra_len = Get16(h + 28);
  const uint64_t data_off = off + kLocalHeaderSize + name_len + extra_len;
  if (data_off > central_directory_offset_ || e.compressed_size > central_directory_offset_ - data_off) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "' (" << e.compressed_size << " bytes at offset "
                              << data_off << ") runs past the end of the data (truncated?)";
  }
  if (name_len != e.name.size() || std::memcmp(h + kLocalHeaderSize, e.name.data(), name_len) != 0) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "': local header names a different file";
  }
  Span span{data_ + data_off, static_cast<size_t>(e.compressed_size)};
  if (check_crc && Crc32(span.data, span.size) != e.crc32) {
    THROW_DATA_ERROR(source_) << "zip entry '" << e.name << "': CRC-32 mismatch (corrupt file)";
  }
  return span;
}

void ZipWriter::Add(const std::string& name, const uint8_t* data, size_t size) {
  THROW_CHECK(!finished_);
  THROW_CHECK_LT(name.size(), 0xFFFFu);
  THROW_CHECK_LT(entries_.size(), 0xFFFEu) << "too many zip entries (the writer has no zip64 support)";
  ZipEntry e;
  e.name = name;
  e.crc32 = Crc32(data, size);
  e.compressed_size = e.uncompressed_size = size;
  e.local_header_offset = out_.size();
  // Pad with an "FB" extra field (PyTorchStreamWriter's choice) so the data starts 64-byte aligned.
  const size_t header_end = out_.size() + kLocalHeaderSize + name.size() + 4;
  const size_t pad = (kAlignment - header_end % kAlignment) % kAlignment;
  const uint64_t new_size = static_cast<uint64_t>(header_end) + pad + size;
  THROW_CHECK_LT(new_size, 0xFFFFFFFFull) << "archive over 4 GiB (the writer has no zip64 support)";
  Put32(out_, kLocalHeaderSignature);
  Put16(out_, 20);      // version needed: 2.0
  Put16(out_, 0);       // flags: sizes and CRC are in this header, no data descriptor
  Put16(out_, 0);       // method: STORED
  Put16(out_, 0);       // time 00:00:00
  Put16(out_, 0x21);    // date 1980-01-01
  Put32(out_, e.crc32);
  Put32(out_, static_cast<uint32_t>(size));
  Put32(out_, static_cast<uint32_t>(size));
  Put16(out_, static_cast<uint16_t>(name.size()));
  Put16(out_, static_cast<uint16_t>(4 + pad));
  out_.insert(out_.end(), name.begin(), name.end());
  out_.push_back('F');
  out_.push_back('B');
  Put16(out_, static_cast<uint16_t>(pad));
  out_.insert(out_.end(), pad, 'Z');
  out_.insert(out_.end(), data, data + size);
  entries_.push_back(std::move(e));
}

std::vector<uint8_t> ZipWriter::Finish() {
  THROW_CHECK(!finished_);
  finished_ = true;
  const size_t cd_offset = out_.size();
  for (const ZipEntry& e : entries_) {
    Put32(out_, kCentralHeaderSignature);
    Put16(out_, 20);  // version made by
    Put16(out_, 20);  // version needed
    Put16(out_, 0);
    Put16(out_, 0);
    Put16(out_, 0);
    Put16(out_, 0x21);
    Put32(out_, e.crc32);
    Put32(out_, static_cast<uint32_t>(e.compressed_size));
    Put32(out_, static_cast<uint32_t>(e.uncompressed_size));
    Put16(out_, static_cast<uint16_t>(e.name.size()));
    Put16(out_, 0);  // extra
    Put16(out_, 0);  // comment
    Put16(out_, 0);  // disk
    Put16(out_, 0);  // internal attributes
    Put32(out_, 0);  // external attributes
    Put32(out_, static_cast<uint32_t>(e.local_header_offset));
    out_.insert(out_.end(), e.name.begin(), e.name.end());
  }
  const size_t cd_size = out_.size() - cd_offset;
  THROW_CHECK_LT(static_cast<uint64_t>(out_.size()) + kEndSize, 0xFFFFFFFFull)
      << "archive over 4 GiB (the writer has no zip64 support)";
  Put32(out_, kEndSignature);
  Put16(out_, 0);
  Put16(out_, 0);
  Put16(out_, static_cast<uint16_t>(entries_.size()));
  Put16(out_, static_cast<uint16_t>(entries_.size()));
  Put32(out_, static_cast<uint32_t>(cd_size));
  Put32(out_, static_cast<uint32_t>(cd_offset));
  Put16(out_, 0);
  return std::move(out_);
}

}  // namespace igev::ckpt::internal
