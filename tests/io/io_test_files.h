// Helpers shared by the io tests: a scratch directory per test, whole-file reads and writes, and
// the message and allocations of a load that is expected to fail.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

#include "formation/core/checkpoint_file.h"
#include "support/alloc_counter.h"

namespace formation::test {

// A scratch directory per test (named after the test and the process), removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("formation_io_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;  // a test may have made the directory read-only
    std::filesystem::permissions(path_, std::filesystem::perms::owner_all, ec);
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path file(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::vector<std::byte> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c.size());
  std::memcpy(b.data(), c.data(), c.size());
  return b;
}

inline void write_raw(const std::filesystem::path& p, const std::vector<std::byte>& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

// What a load that should fail did: the CheckpointError's message ("loaded" when none was
// thrown) and the heap allocations made meanwhile.
struct CountedLoad {
  std::string what;
  AllocStats stats;
};

template <class Load>
CountedLoad count_failed_load(Load&& load) {
  CountedLoad r;
  {
    AllocCounter counter;
    try {
      load();
      r.what = "loaded";
    } catch (const CheckpointError& e) {
      r.what = e.what();
    }
    r.stats = counter.stats();
  }
  return r;
}

}  // namespace formation::test
