// SHA-256 (FIPS 180-4) of bytes and of files, as lowercase hex: the content hashes that identify
// a release's inputs and the release itself. Sha256 is a value accumulating bytes; use one per
// thread. Sha256File throws Error(kIo) naming a file that cannot be read.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace capgrasp {

class Sha256 {
 public:
  Sha256();
  void Update(const void* data, std::size_t size);
  void Update(std::string_view text) { Update(text.data(), text.size()); }
  std::string HexDigest();  // finishes the hash; the object is then spent

 private:
  void Block(const std::uint8_t* block);
  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes
};

std::string Sha256Hex(std::string_view text);
// The file's hash, and its size in bytes in *bytes when given.
std::string Sha256File(const std::filesystem::path& path, std::uintmax_t* bytes = nullptr);

}  // namespace capgrasp
