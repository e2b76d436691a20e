#include "shipped_models.h"

#include <cstdlib>
#include <filesystem>

#include "dgcs/error.h"

namespace dgcs::cli {

namespace fs = std::filesystem;

std::vector<std::string> shipped_model_folders() {
  std::vector<std::string> out;
  if (const char* env = std::getenv("DGCS_MODELS"); env && *env) out.push_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path dir = exe.parent_path();
    out.push_back((dir / ".." / ".." / "models").lexically_normal().string());
    out.push_back((dir / ".." / "share" / "dgcs" / "models").lexically_normal().string());
  }
  return out;
}

std::string shipped_model(const std::string& task) {
  std::string searched;
  for (const std::string& d : shipped_model_folders()) {
    const fs::path p = fs::path(d) / (task + ".safetensors");
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p.string();
    searched += (searched.empty() ? "" : ", ") + d;
  }
  throw Error("no --model given and no shipped model for task \"" + task + "\" (looked for " + task + ".safetensors in " +
              (searched.empty() ? std::string("no folder") : searched) + "; set DGCS_MODELS or pass --model)");
}

std::string shipped_pool(const std::string& model, const std::string& task) {
  const fs::path p = fs::path(model).parent_path() / (task + "-pool.npz");
  std::error_code ec;
  return fs::is_regular_file(p, ec) ? p.string() : std::string();
}

}  // namespace dgcs::cli
