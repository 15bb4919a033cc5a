// The run directory: config.toml, metrics.jsonl, checkpoints/ckpt-<iteration>.bin, actor.bin and
// the learning-curve PNG. Files are replaced through formation::write_file_atomically
// (core/atomic_file.h), so a SIGKILL at any moment leaves either the old or the new file, never a
// torn one; what it may leave besides is a temporary, which the next command removes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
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

std::vector<std::byte> read_file_bytes(const fs::path& path);  // throws naming the file

// Full checkpoints present, sorted by iteration (oldest first).
struct CheckpointEntry {
  std::int64_t iteration;
  fs::path path;
};
std::vector<CheckpointEntry> list_checkpoints(const RunPaths& paths);
// Deletes all but the newest `keep` checkpoints and leftover temporary files.
void rotate_checkpoints(const RunPaths& paths, int keep);
// The leftover temporaries (formation::is_leftover_temporary) of the run directory and of its
// checkpoints/: what `formation train` (fresh, --force, --resume) and the sweep remove before
// they write.
void remove_leftover_temporaries(const RunPaths& paths);

// True when dir does not exist or is an empty directory.
bool is_empty_or_missing(const fs::path& dir);

}  // namespace formation::trainer
