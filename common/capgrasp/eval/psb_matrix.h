// Distance matrices in the Princeton Shape Benchmark's own binary format, so that the
// benchmark's psbTable / psbPlot tools can score our rankings: N x N float32 values, row-major
// (row = query, column = model), in the order of the .cla file's models, native byte order
// (little-endian on the machines we run), no header. psbTable leaves each query's own model
// out of its list, as our measures do by default (retrieval_measures.h).
// Pure functions of their inputs and the file; thread-safe for distinct files.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <vector>

namespace capgrasp::eval {

// Writes n x n values (each narrowed to float32). Throws Error(kInvalidInput) when
// matrix.size() != n * n or a value is not finite, Error(kIo) when the file cannot be written.
void WritePsbMatrix(const std::filesystem::path& path,
                    std::span<const double> matrix,
                    std::size_t n);

// Reads a matrix written as above; *n is set to its side. Throws Error(kInvalidInput) naming the
// file when its size is not 4 n^2 bytes for a whole n, Error(kIo) when it cannot be read.
std::vector<double> ReadPsbMatrix(const std::filesystem::path& path, std::size_t* n);

}  // namespace capgrasp::eval
