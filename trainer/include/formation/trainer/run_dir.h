// The run directory: config.toml, metrics.jsonl, checkpoints/ckpt-<iteration>.bin, actor.bin and
// the learning-curve PNG. Files are replaced atomically (temporary file in the same directory,
// fsync, rename, fsync of the directory), so a SIGKILL at any moment leaves either the old or the
// new file, never a torn one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace formation::trainer {

namespace fs = std::filesystem;

struct RunPaths {
  fs::path dir;
  fs::path config() const { return dir / "config.toml"; }
  fs::path metrics() const { return dir / "metrics.jsonl"; }
  fs::path checkpoints() const { return dir / "checkpoints"; }
  fs::path actor() const { return dir / "actor.bin"; }
  fs::path curve_png() const { return dir / "learning_curve.png"; }
  fs::path checkpoint(std::int64_t iteration) const;
};

// Writes bytes to path atomically. Throws std::runtime_error naming the file.
void write_file_atomic(const fs::path& path, std::span<const std::byte> bytes);
void write_file_atomic(const fs::path& path, const std::string& text);
std::vector<std::byte> read_file_bytes(const fs::path& path);  // throws naming the file

// Full checkpoints present, sorted by iteration (oldest first).
struct CheckpointEntry {
  std::int64_t iteration;
  fs::path path;
};
std::vector<CheckpointEntry> list_checkpoints(const RunPaths& paths);
// Deletes all but the newest `keep` checkpoints and leftover temporary files.
void rotate_checkpoints(const RunPaths& paths, int keep);
void remove_temporaries(const fs::path& dir);

// True when dir does not exist or is an empty directory.
bool is_empty_or_missing(const fs::path& dir);

}  // namespace formation::trainer
