#include "formation/trainer/run_dir.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "formation/core/atomic_file.h"

namespace formation::trainer {
namespace {

[[noreturn]] void io_fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what + " (" + std::strerror(errno) + ")");
}

}  // namespace

fs::path RunPaths::checkpoint(std::int64_t iteration) const {
  char name[64];
  std::snprintf(name, sizeof(name), "ckpt-%012lld.bin", static_cast<long long>(iteration));
  return checkpoints() / name;
}

std::vector<std::byte> read_file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) io_fail(path, "cannot read");
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::vector<std::byte> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (!in) io_fail(path, "read failed");
  return bytes;
}

std::vector<CheckpointEntry> list_checkpoints(const RunPaths& paths) {
  std::vector<CheckpointEntry> out;
  std::error_code ec;
  if (!fs::is_directory(paths.checkpoints(), ec)) return out;
  for (const auto& entry : fs::directory_iterator(paths.checkpoints())) {
    const std::string name = entry.path().filename().string();
    if (name.size() != 21 || name.rfind("ckpt-", 0) != 0 || name.substr(17) != ".bin") continue;
    const std::string digits = name.substr(5, 12);
    if (digits.find_first_not_of("0123456789") != std::string::npos) continue;
    out.push_back({std::stoll(digits), entry.path()});
  }
  std::sort(out.begin(), out.end(), [](const CheckpointEntry& a, const CheckpointEntry& b) {
    return a.iteration < b.iteration;
  });
  return out;
}

void remove_leftover_temporaries(const RunPaths& paths) {
  formation::remove_leftover_temporaries(paths.dir);
  formation::remove_leftover_temporaries(paths.checkpoints());
}

void rotate_checkpoints(const RunPaths& paths, int keep) {
  const auto list = list_checkpoints(paths);
  const std::size_t k = static_cast<std::size_t>(std::max(keep, 1));
  for (std::size_t i = 0; i + k < list.size(); ++i) {
    std::error_code ec;
    fs::remove(list[i].path, ec);
  }
  formation::remove_leftover_temporaries(paths.checkpoints());
}

bool is_empty_or_missing(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return true;
  return fs::is_directory(dir, ec) && fs::is_empty(dir, ec);
}

}  // namespace formation::trainer
