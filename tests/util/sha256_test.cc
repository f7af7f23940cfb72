// SHA-256 against the FIPS 180-4 examples, across block boundaries and fed in pieces; files.
#include "capgrasp/util/sha256.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

TEST(Sha256, KnownAnswers) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, PiecesAndFilesHashLikeTheWhole) {
  std::string text;
  for (int i = 0; i < 300; ++i) text += static_cast<char>(i * 7);
  Sha256 h;
  for (std::size_t i = 0; i < text.size(); i += 13) h.Update(text.substr(i, 13));
  EXPECT_EQ(h.HexDigest(), Sha256Hex(text));
  const auto path = testing::ScratchDir("sha") / "f.bin";
  testing::WriteBytes(path, text);
  std::uintmax_t bytes = 0;
  EXPECT_EQ(Sha256File(path, &bytes), Sha256Hex(text));
  EXPECT_EQ(bytes, text.size());
  EXPECT_THROW(Sha256File(path.parent_path() / "missing"), Error);
}

}  // namespace
}  // namespace capgrasp
