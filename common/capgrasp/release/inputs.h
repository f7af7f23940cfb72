// The builder's inputs by content: each --input (and the --classes file) by canonical path with
// a SHA-256 over what it names, so a rerun from another directory, through a symbolic link or
// with a relative path resumes, and a changed input is refused rather than silently mixed in.
// Pure functions of the files; thread-compatible.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capgrasp/release/sources.h"

namespace capgrasp::release {

// A JSON array, one object per input in the given order: {"path": canonical path, "kind":
// "directory" or "file", "sha256": hex, "files": mesh files named, "bytes": their total size,
// "file_sha256": {path relative to the input's directory: hex} of each mesh file}.
// The hash covers a file input's own bytes and, for every mesh file the input names (as
// DiscoverSources finds them, in its order), its path relative to the input's directory and its
// bytes. Throws Error(kIo) for an input that cannot be read.
std::string DescribeInputsJson(const std::vector<std::filesystem::path>& inputs,
                               const SourceOptions& options);

// {"path": canonical, "sha256": hex} of one file as a JSON object text (the --classes file in
// the release parameters); "null" when `path` is empty.
std::string DescribeFileJson(const std::filesystem::path& path);

}  // namespace capgrasp::release
