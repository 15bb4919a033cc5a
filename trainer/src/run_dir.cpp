#include "formation/trainer/run_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace formation::trainer {
namespace {

[[noreturn]] void io_fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what + " (" + std::strerror(errno) + ")");
}

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: some file systems do not allow it
  ::fsync(fd);
  ::close(fd);
}

constexpr const char* kTempPrefix = ".tmp-";

}  // namespace

fs::path RunPaths::checkpoint(std::int64_t iteration) const {
  char name[64];
  std::snprintf(name, sizeof(name), "ckpt-%012lld.bin", static_cast<long long>(iteration));
  return checkpoints() / name;
}

void write_file_atomic(const fs::path& path, std::span<const std::byte> bytes) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path temp = dir / (std::string(kTempPrefix) + path.filename().string() + "." +
                               std::to_string(::getpid()));
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) io_fail(temp, "cannot create");
  const std::byte* data = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      ::unlink(temp.c_str());
      io_fail(temp, "write failed");
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    ::unlink(temp.c_str());
    io_fail(temp, "fsync failed");
  }
  ::close(fd);
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    ::unlink(temp.c_str());
    io_fail(path, "rename failed");
  }
  fsync_dir(dir);
}

void write_file_atomic(const fs::path& path, const std::string& text) {
  write_file_atomic(path, std::as_bytes(std::span(text.data(), text.size())));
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

void remove_temporaries(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().rfind(kTempPrefix, 0) == 0) fs::remove(entry.path(), ec);
  }
}

void rotate_checkpoints(const RunPaths& paths, int keep) {
  const auto list = list_checkpoints(paths);
  const std::size_t k = static_cast<std::size_t>(std::max(keep, 1));
  for (std::size_t i = 0; i + k < list.size(); ++i) {
    std::error_code ec;
    fs::remove(list[i].path, ec);
  }
  remove_temporaries(paths.checkpoints());
}

bool is_empty_or_missing(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return true;
  return fs::is_directory(dir, ec) && fs::is_empty(dir, ec);
}

}  // namespace formation::trainer
