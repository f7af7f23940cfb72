// The web viewer's static files (server/viewer/: the page, its ES modules and styles; three.js
// as pinned in server/viewer/package.json), compiled into the server. Immutable data:
// thread-safe.
#pragma once

#include <optional>
#include <string_view>

namespace capgrasp::server {

struct StaticFile {
  std::string_view content_type;
  std::string_view bytes;
};

// The file served as /viewer/NAME ("index.html" is also GET /); nullopt when there is none.
std::optional<StaticFile> FindViewerFile(std::string_view name);
// Whether three.js was installed (make deps) when the server was built.
bool ViewerHasThree();

}  // namespace capgrasp::server
