// Minimal zip container support for torch.save archives (standard library only).
//
// Reader: parses the end-of-central-directory record (zip64 too, which PyTorch's writer always
// emits), the central directory, and each entry's local header. Sizes, CRCs and offsets are taken
// from the central directory, because torch.save sets flag bit 3 and leaves them zero in the local
// headers (the real values follow the data in a data descriptor). Only STORED entries can be read;
// a compressed entry is rejected when it is read, with its method named.
//
// Writer: STORED entries only, each entry's data 64-byte aligned through a "FB" padding extra
// field in the local header, exactly like PyTorch's PyTorchStreamWriter, so that torch.load (and
// any zip tool) reads the result. No zip64: the writer refuses archives over 4 GiB or 65535 entries.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace igev::ckpt::internal {

// CRC-32 (IEEE 802.3, as zip uses), continuing from `crc` (0 to start).
uint32_t Crc32(const uint8_t* data, size_t size, uint32_t crc = 0);

struct ZipEntry {
  std::string name;
  uint16_t method = 0;           // 0 = STORED, 8 = deflate, ...
  uint32_t crc32 = 0;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
  uint64_t local_header_offset = 0;
};

// Read-only view of a zip archive held in memory. The bytes must outlive the reader.
class ZipReader {
 public:
  // Parses the directory; throws igev::DataError(source, ...) if the archive is malformed.
  ZipReader(const uint8_t* data, size_t size, std::string source);

  const std::vector<ZipEntry>& entries() const { return entries_; }
  // Index of the entry with this exact name, or -1.
  int Find(const std::string& name) const;

  // Location of an entry's bytes inside the archive, after checking that the entry is STORED, its
  // local header is sound and its data lies inside the file. Verifies the CRC if `check_crc`.
  struct Span {
    const uint8_t* data;
    size_t size;
  };
  Span EntryData(int index, bool check_crc = true) const;

  const std::string& source() const { return source_; }

 private:
  const uint8_t* data_;
  size_t size_;
  std::string source_;
  std::vector<ZipEntry> entries_;
  uint64_t central_directory_offset_ = 0;
};

// Builds a STORED zip archive in memory with 64-byte aligned entry data.
class ZipWriter {
 public:
  void Add(const std::string& name, const uint8_t* data, size_t size);
  void Add(const std::string& name, const std::string& data) {
    Add(name, reinterpret_cast<const uint8_t*>(data.data()), data.size());
  }
  // Appends the central directory and end record; returns the whole archive.
  std::vector<uint8_t> Finish();

 private:
  std::vector<uint8_t> out_;
  std::vector<ZipEntry> entries_;
  bool finished_ = false;
};

}  // namespace igev::ckpt::internal
