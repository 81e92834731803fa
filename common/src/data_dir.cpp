#include "tribo/common/data_dir.hpp"

#include <cstdlib>
#include <stdexcept>
#include <system_error>

namespace tribo {
namespace fs = std::filesystem;

namespace {

bool holds_qos(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "qos.xml", ec);
}

// Whether `path` lies inside `dir` (both canonical).
bool inside(const fs::path& path, const fs::path& dir) {
  auto d = dir.begin();
  for (auto p = path.begin(); d != dir.end(); ++p, ++d) {
    if (p == path.end() || *p != *d) return false;
  }
  return true;
}

}  // namespace

std::optional<fs::path> source_tree() {
  std::error_code ec;
  const fs::path exe_dir = fs::canonical("/proc/self/exe", ec).parent_path();
  if (ec) return std::nullopt;
  const fs::path build_dir = fs::weakly_canonical(TRIBO_BUILD_DIR, ec);
  if (ec || !inside(exe_dir, build_dir)) return std::nullopt;
  return fs::path(TRIBO_SOURCE_CONFIG_DIR).parent_path();
}

fs::path data_dir() {
  if (const char* env = std::getenv("TRIBO_DATA_DIR")) {
    if (!holds_qos(env)) {
      throw std::runtime_error(std::string("TRIBO_DATA_DIR=") + env + " holds no qos.xml: point it at tribo's share " +
                               "directory (/usr/share/tribo when installed, config/ in a checkout) or unset it");
    }
    return env;
  }
  std::error_code ec;
  const fs::path exe_dir = fs::canonical("/proc/self/exe", ec).parent_path();
  const fs::path installed = exe_dir.parent_path() / "share" / "tribo";
  if (!ec && holds_qos(installed)) return installed;
  if (source_tree() && holds_qos(TRIBO_SOURCE_CONFIG_DIR)) return TRIBO_SOURCE_CONFIG_DIR;
  throw std::runtime_error("tribo's shared files (qos.xml) are neither in " + installed.string() +
                           " nor, for a build tree, in " TRIBO_SOURCE_CONFIG_DIR +
                           ": reinstall the package, or set TRIBO_DATA_DIR, or pass --qos and --config");
}

fs::path data_file(const std::string& name) {
  const fs::path file = data_dir() / name;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) {
    throw std::runtime_error(file.string() + " not found: the installation is incomplete (reinstall tribo) or pass "
                             "the file's path yourself");
  }
  return file;
}

}  // namespace tribo
