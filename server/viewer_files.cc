#include "viewer_files.h"

// The generated header (cmake/EmbedFiles.cmake) is large: only this file includes it.
#include "viewer_files_generated.h"

namespace capgrasp::server {

std::optional<StaticFile> FindViewerFile(std::string_view name) {
  for (const viewer::EmbeddedFile& f : viewer::kFiles)
    if (f.name == name) return StaticFile{f.content_type, f.bytes};
  return std::nullopt;
}

bool ViewerHasThree() { return CAPGRASP_VIEWER_THREE != 0; }

}  // namespace capgrasp::server
