// The PSB binary distance matrix: written as N x N float32 row-major with no header, read back
// to the same values, and scored by our measures as psbTable's definitions give by hand on a
// 6-model matrix (NN, first tier, second tier; the query itself left out, ties to the lower
// index); bad sizes and files are refused naming the file.
#include "capgrasp/eval/psb_matrix.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "capgrasp/eval/retrieval_measures.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp::eval {
namespace {

// Classes A = {0, 1, 2}, B = {3, 4, 5} (C = 3, so C - 1 = 2 relevant per query). Rows are
// queries; the diagonal is ignored (psbTable leaves the query out).
std::vector<double> SixMatrix() {
  return {
      0.0, 0.5, 0.9, 0.2, 0.6, 0.95,  // 0: 3(B) 1(A) 4(B) 2(A) 5   NN 0, FT 1/2, ST 2/2
      0.1, 0.0, 0.3, 0.5, 0.5, 0.5,   // 1: 0(A) 2(A) ...          NN 1, FT 2/2, ST 2/2
      0.4, 0.4, 0.0, 0.1, 0.4, 0.8,   // 2: 3(B) 0(A) 1(A) 4 5     NN 0, FT 1/2, ST 2/2 (tie 0,1,4)
      0.7, 0.7, 0.7, 0.0, 0.2, 0.3,   // 3: 4(B) 5(B) ...          NN 1, FT 2/2, ST 2/2
      0.1, 0.2, 0.3, 0.4, 0.0, 0.5,   // 4: 0 1 2 3(B) 5(B)        NN 0, FT 0/2, ST 1/2
      0.3, 0.5, 0.6, 0.3, 0.9, 0.0,   // 5: 0(A) 3(B) 1 2 4(B)     NN 0, FT 1/2, ST 1/2 (tie 0,3)
  };
}

TEST(PsbMatrix, WrittenAsFloat32RowMajorAndScoredAsPsbTableDefines) {
  const auto dir = testing::ScratchDir("psb_matrix");
  const auto path = dir / "six.matrix";
  const std::vector<double> d = SixMatrix();
  WritePsbMatrix(path, d, 6);
  EXPECT_EQ(std::filesystem::file_size(path), 6u * 6u * 4u);  // no header
  std::ifstream f(path, std::ios::binary);
  std::vector<float> raw(36);
  f.read(reinterpret_cast<char*>(raw.data()), 36 * 4);
  for (std::size_t i = 0; i < 36; ++i) EXPECT_EQ(raw[i], static_cast<float>(d[i])) << i;
  std::size_t n = 0;
  const std::vector<double> back = ReadPsbMatrix(path, &n);
  ASSERT_EQ(n, 6u);
  const std::vector<std::string> names = {"A", "A", "A", "B", "B", "B"};
  const RetrievalResult r = EvaluateMatrix(MakeLabels(names), back);
  EXPECT_NEAR(r.micro.nn, 2.0 / 6, 1e-12);
  EXPECT_NEAR(r.micro.first_tier, (0.5 + 1 + 0.5 + 1 + 0 + 0.5) / 6, 1e-12);
  EXPECT_NEAR(r.micro.second_tier, (1 + 1 + 1 + 1 + 0.5 + 0.5) / 6, 1e-12);
  ASSERT_EQ(r.queries.size(), 6u);
  EXPECT_EQ(r.queries[2].ranked_items, (std::vector<int>{3, 0, 1, 4, 5}));  // ties by index
  EXPECT_EQ(r.queries[5].ranked_items, (std::vector<int>{0, 3, 1, 2, 4}));
}

TEST(PsbMatrix, BadSizesAndValuesAreRefusedNamingTheFile) {
  const auto dir = testing::ScratchDir("psb_matrix_bad");
  const std::vector<double> d = SixMatrix();
  try {
    WritePsbMatrix(dir / "five.matrix", d, 5);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("five.matrix"), std::string::npos);
  }
  std::vector<double> nan = d;
  nan[7] = std::nan("");
  EXPECT_THROW(WritePsbMatrix(dir / "nan.matrix", nan, 6), Error);
  {
    std::ofstream f(dir / "odd.matrix", std::ios::binary);
    f << "0123456789";  // 10 bytes: not 4 n^2
  }
  std::size_t n = 0;
  try {
    ReadPsbMatrix(dir / "odd.matrix", &n);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("odd.matrix"), std::string::npos);
  }
  EXPECT_THROW(ReadPsbMatrix(dir / "absent.matrix", &n), Error);
}

}  // namespace
}  // namespace capgrasp::eval
