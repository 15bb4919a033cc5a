// write_file_atomically: the bytes arrive whole, a failed write leaves the old file and no
// temporary, a killed write leaves only a temporary that is_leftover_temporary() recognises and
// remove_leftover_temporaries() removes.
#include "formation/core/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "io_test_files.h"

namespace formation {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string text_of(const fs::path& p) {
  const std::vector<std::byte> bytes = test::read_file(p);
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

// The message of the FileWriteError that writing `text` to p throws ("" when none is thrown).
std::string write_error(const fs::path& p, const std::string& text) {
  try {
    write_file_atomically(p, text);
  } catch (const FileWriteError& e) {
    return e.what();
  }
  return "";
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

TEST(AtomicFile, WritesTheBytesAndLeavesOnlyTheFile) {
  TempDir dir;
  const fs::path p = dir.path() / "config.toml";
  write_file_atomically(p, std::string_view("seed = 1\n"));
  EXPECT_EQ(text_of(p), "seed = 1\n");
  const std::vector<std::byte> bytes = {std::byte{0}, std::byte{255}, std::byte{7}};
  write_file_atomically(p, bytes);
  EXPECT_EQ(test::read_file(p), bytes);
  write_file_atomically(p, std::string_view());
  EXPECT_EQ(fs::file_size(p), 0U);
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"config.toml"});
}

TEST(AtomicFile, PiecesArriveInOrder) {
  TempDir dir;
  const fs::path p = dir.path() / "pieces";
  const std::string a = "head|", b, c = "tail";
  const std::span<const std::byte> pieces[] = {
      std::as_bytes(std::span(a)), std::as_bytes(std::span(b)), std::as_bytes(std::span(c))};
  write_pieces_atomically(p, pieces);
  EXPECT_EQ(text_of(p), "head|tail");
}

TEST(AtomicFile, ParentThatIsAFileFailsCleanly) {
  TempDir dir;
  const fs::path parent = dir.path() / "plain";
  write_file_atomically(parent, std::string_view("untouched"));
  const fs::path p = parent / "child";
  const std::string what = write_error(p, "x");
  EXPECT_TRUE(starts_with(what, p.string() + ": cannot write: creating the temporary file " +
                                    ".child.tmp-" + std::to_string(::getpid()) + "-"))
      << what;
  EXPECT_NE(what.find("failed: Not a directory"), std::string::npos) << what;
  EXPECT_EQ(text_of(parent), "untouched");
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"plain"});
}

TEST(AtomicFile, MissingDirectoryFailsCleanly) {
  TempDir dir;
  const fs::path p = dir.path() / "no" / "such" / "dir.bin";
  const std::string what = write_error(p, "x");
  EXPECT_TRUE(starts_with(what, p.string() + ": cannot write: creating the temporary file"))
      << what;
  EXPECT_NE(what.find("failed: No such file or directory"), std::string::npos) << what;
  EXPECT_TRUE(names_in(dir.path()).empty());
}

TEST(AtomicFile, FailedRenameLeavesNoTemporary) {
  TempDir dir;
  const fs::path p = dir.path() / "occupied";
  fs::create_directories(p / "inside");  // rename(file, non-empty directory) fails
  const std::string what = write_error(p, "x");
  EXPECT_TRUE(starts_with(what, p.string() + ": cannot write: rename failed: ")) << what;
  EXPECT_TRUE(fs::is_directory(p / "inside"));
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"occupied"});
}

TEST(AtomicFile, ReadOnlyDirectoryFailsCleanly) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
  TempDir dir;
  const fs::path ro = dir.path() / "ro";
  fs::create_directories(ro);
  write_file_atomically(ro / "f", std::string_view("old"));
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
  const std::string what = write_error(ro / "f", "new");
  fs::permissions(ro, fs::perms::owner_all);
  EXPECT_NE(what.find("Permission denied"), std::string::npos) << what;
  EXPECT_EQ(text_of(ro / "f"), "old");
  EXPECT_EQ(names_in(ro), std::vector<std::string>{"f"});
}

// A process killed in the middle of the write (here by SIGXFSZ, at its 4 KiB file size limit)
// leaves the old file and its temporary; the cleanup recognises and removes exactly that.
TEST(AtomicFile, KilledWriteLeavesARecognisedTemporary) {
  TempDir dir;
  const fs::path p = dir.path() / "actor.bin";
  write_file_atomically(p, std::string_view("old"));
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::prctl(PR_SET_DUMPABLE, 0);  // no core dump of the killed child
    rlimit no_core{0, 0};
    ::setrlimit(RLIMIT_CORE, &no_core);
    rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    std::signal(SIGXFSZ, SIG_DFL);
    try {
      write_file_atomically(p, std::string(1 << 20, 'x'));
    } catch (...) {
    }
    ::_exit(0);  // not reached: the write past the limit kills the child
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGXFSZ) << status;
  EXPECT_EQ(text_of(p), "old");
  const std::vector<std::string> names = names_in(dir.path());
  ASSERT_EQ(names.size(), 2U);
  EXPECT_EQ(names[1], "actor.bin");
  EXPECT_TRUE(starts_with(names[0], ".actor.bin.tmp-" + std::to_string(pid) + "-")) << names[0];
  EXPECT_TRUE(is_leftover_temporary(names[0])) << names[0];
  EXPECT_EQ(fs::file_size(dir.path() / names[0]), 4096U);
  EXPECT_EQ(remove_leftover_temporaries(dir.path()), 1);
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"actor.bin"});
}

TEST(AtomicFile, ConcurrentWritersOfOneFileShareNoTemporary) {
  TempDir dir;
  const fs::path p = dir.path() / "shared";
  std::vector<std::thread> writers;
  for (int t = 0; t < 4; ++t) {
    writers.emplace_back([&p, t] {
      for (int i = 0; i < 25; ++i) write_file_atomically(p, std::string(1000, char('a' + t)));
    });
  }
  for (std::thread& w : writers) w.join();
  const std::string text = text_of(p);
  ASSERT_EQ(text.size(), 1000U);
  EXPECT_EQ(std::count(text.begin(), text.end(), text[0]), 1000);  // one writer's, whole
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"shared"});
}

TEST(AtomicFile, PredicateRecognisesOnlyThePattern) {
  for (const char* name :
       {".actor.bin.tmp-13937-0", ".config.toml.tmp-1-22", ".x.tmp-0-0",
        ".ckpt-000000000010.bin.tmp-4-18446744073709551615", "..x.tmp-1-2", ".a.tmp-1.tmp-2-3"}) {
    EXPECT_TRUE(is_leftover_temporary(name)) << name;
  }
  for (const char* name : {"actor.bin", ".bashrc", "", ".", "x.tmp-1-2", ".tmp-1-2", ".x.tmp-1-",
                           ".x.tmp--2", ".x.tmp-1-2a", ".x.tmp-12", ".x.tmp-a-1", ".x.tmp-1-2-3",
                           // the two names of the helpers this one replaced
                           "actor.bin.tmp.13937", ".tmp-config.toml.123"}) {
    EXPECT_FALSE(is_leftover_temporary(name)) << name;
  }
}

TEST(AtomicFile, RemoveLeftoverTemporariesTakesOnlyTemporaries) {
  TempDir dir;
  const std::vector<std::string> temporaries = {".actor.bin.tmp-13937-0", ".config.toml.tmp-2-5"};
  const std::vector<std::string> kept = {".bashrc", "actor.bin", "actor.bin.tmp.13937",
                                         "config.toml"};
  for (const std::string& n : temporaries)
    write_file_atomically(dir.file(n), std::string_view("t"));
  for (const std::string& n : kept) write_file_atomically(dir.file(n), std::string_view("k"));
  fs::create_directories(dir.path() / ".sub.tmp-1-1");  // a directory is never removed
  fs::create_directories(dir.path() / "checkpoints");
  write_file_atomically(dir.path() / "checkpoints" / ".ckpt.tmp-1-1", std::string_view("t"));

  EXPECT_EQ(remove_leftover_temporaries(dir.path()), 2);
  std::vector<std::string> expected = kept;
  expected.push_back(".sub.tmp-1-1");
  expected.push_back("checkpoints");
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(names_in(dir.path()), expected);
  // Only the directory given, not its subdirectories.
  EXPECT_EQ(names_in(dir.path() / "checkpoints"), std::vector<std::string>{".ckpt.tmp-1-1"});
  EXPECT_EQ(remove_leftover_temporaries(dir.path() / "checkpoints"), 1);
  EXPECT_EQ(remove_leftover_temporaries(dir.path() / "missing"), 0);
}

}  // namespace
}  // namespace formation
