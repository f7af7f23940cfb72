#include "capgrasp/eval/psb_matrix.h"

#include <cmath>
#include <fstream>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp::eval {

void WritePsbMatrix(const std::filesystem::path& path,
                    std::span<const double> matrix,
                    std::size_t n) {
  if (matrix.size() != n * n)
    ThrowInvalid(path.string() + ": " + std::to_string(matrix.size()) +
                 " distances for a matrix of " + std::to_string(n) + " x " + std::to_string(n));
  std::vector<float> values(matrix.size());
  for (std::size_t i = 0; i < matrix.size(); ++i) {
    if (!std::isfinite(matrix[i]))
      ThrowInvalid(path.string() + ": distance (" + std::to_string(i / n) + ", " +
                   std::to_string(i % n) + ") is not finite");
    values[i] = static_cast<float>(matrix[i]);
  }
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(values.data()),
          static_cast<std::streamsize>(values.size() * sizeof(float)));
  f.close();
  if (!f) throw Error(ErrorKind::kIo, path.string() + ": cannot write the distance matrix");
}

std::vector<double> ReadPsbMatrix(const std::filesystem::path& path, std::size_t* n) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(ErrorKind::kIo, path.string() + ": cannot read the distance matrix");
  f.seekg(0, std::ios::end);
  const auto bytes = static_cast<std::size_t>(f.tellg());
  f.seekg(0);
  const std::size_t values = bytes / sizeof(float);
  const auto side = static_cast<std::size_t>(std::llround(std::sqrt(static_cast<double>(values))));
  if (bytes % sizeof(float) != 0 || side * side != values)
    ThrowInvalid(path.string() + ": " + std::to_string(bytes) +
                 " bytes is not an N x N float32 matrix");
  std::vector<float> raw(values);
  f.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(bytes));
  if (!f) throw Error(ErrorKind::kIo, path.string() + ": cannot read the distance matrix");
  *n = side;
  return {raw.begin(), raw.end()};
}

}  // namespace capgrasp::eval
