#include "formation/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <system_error>

namespace formation {
namespace {

constexpr std::string_view kTemporaryMarker = ".tmp-";

std::string system_reason(int err) { return std::generic_category().message(err); }

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& step, int err) {
  throw FileWriteError(path.string() + ": cannot write: " + step +
                       " failed: " + system_reason(err));
}

// Distinct per write of this process, so that two threads replacing the same file do not share
// a temporary.
std::uint64_t next_write_number() {
  static std::atomic<std::uint64_t> counter{0};
  return counter.fetch_add(1, std::memory_order_relaxed);
}

std::filesystem::path temporary_path(const std::filesystem::path& path, std::uint64_t n) {
  std::string name = ".";
  name += path.filename().string();
  name += kTemporaryMarker;
  name += std::to_string(static_cast<long long>(::getpid()));
  name += '-';
  name += std::to_string(n);
  return path.parent_path() / name;
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Creates a temporary that did not exist (O_EXCL): a name left by an earlier process of the
// same pid (or one on another host sharing the directory) is skipped, never written through.
int create_temporary(const std::filesystem::path& path, std::filesystem::path& tmp) {
  constexpr int kAttempts = 1000;
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    tmp = temporary_path(path, next_write_number());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0) return fd;
    const int err = errno;
    if (err != EEXIST) fail(path, "creating the temporary file " + tmp.filename().string(), err);
  }
  fail(path, "creating the temporary file " + tmp.filename().string(), EEXIST);
}

}  // namespace

void write_pieces_atomically(const std::filesystem::path& path,
                             std::span<const std::span<const std::byte>> pieces) {
  std::filesystem::path tmp;
  const int fd = create_temporary(path, tmp);
  const auto undo = [&](const std::string& step, int err) {
    ::unlink(tmp.c_str());
    fail(path, step, err);
  };
  for (const std::span<const std::byte> piece : pieces) {
    const std::byte* p = piece.data();
    std::size_t left = piece.size();
    while (left > 0) {
      // At most 1 GiB per call: Linux writes no more than about 2 GiB at once anyway.
      const ssize_t w = ::write(fd, p, std::min<std::size_t>(left, std::size_t{1} << 30));
      if (w < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd);
        undo("write", err);
      }
      p += w;
      left -= static_cast<std::size_t>(w);
    }
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    undo("fsync", err);
  }
  // Some file systems (NFS) report a failed write only here.
  if (::close(fd) != 0) {
    const int err = errno;
    undo("close", err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    undo("rename", err);
  }
  std::filesystem::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    // The new file is already in place; a directory that cannot be fsync'ed (some file systems
    // refuse) only weakens durability across a power cut, not atomicity.
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_file_atomically(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  const std::span<const std::byte> one[] = {bytes};
  write_pieces_atomically(path, one);
}

void write_file_atomically(const std::filesystem::path& path, std::string_view text) {
  write_file_atomically(path, std::as_bytes(std::span(text.data(), text.size())));
}

bool is_leftover_temporary(std::string_view name) {
  if (name.size() < 2 || name.front() != '.') return false;
  const std::size_t marker = name.rfind(kTemporaryMarker);
  if (marker == std::string_view::npos || marker < 2) return false;  // "." + at least one char
  const std::string_view numbers = name.substr(marker + kTemporaryMarker.size());
  const std::size_t dash = numbers.find('-');
  if (dash == std::string_view::npos) return false;
  return all_digits(numbers.substr(0, dash)) && all_digits(numbers.substr(dash + 1));
}

int remove_leftover_temporaries(const std::filesystem::path& dir) {
  std::error_code ec;
  int removed = 0;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!is_leftover_temporary(it->path().filename().string())) continue;
    std::error_code file_ec;
    if (!it->is_regular_file(file_ec)) continue;
    if (std::filesystem::remove(it->path(), file_ec)) ++removed;
  }
  return removed;
}

}  // namespace formation
