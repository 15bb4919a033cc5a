// Atomic file replacement: the one way the project writes a file that a reader must see whole
// (checkpoints, actor.bin, config.toml, metrics.jsonl's rewrite, sweep.json and sweep.csv).
//
// write_file_atomically(path, ...) writes a temporary file in path's directory, fsyncs it,
// renames it over path and fsyncs the directory. A reader, or the next run after a SIGKILL,
// sees the old file or the new one, never a torn one. On failure the temporary is removed, the
// old file is untouched and FileWriteError names path.
//
// The temporary's name has one pattern, which is_leftover_temporary() recognises:
//
//   .<file name>.tmp-<pid>-<n>        e.g. .actor.bin.tmp-13937-4
//
// <pid> is the writing process, <n> counts its writes, so no two writers of one directory share
// a name. Only a process killed between creating the temporary and the rename leaves one behind;
// remove_leftover_temporaries(dir) is the cleanup every command uses for such leftovers. The
// leading dot keeps them out of `ls`; the suffix keeps them out of every file list the project
// reads (ckpt-*.bin, config.toml, ...).
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace formation {

// A failed write: what() is one line, "<path>: cannot write: <step> failed: <system's reason>".
class FileWriteError : public std::runtime_error {
 public:
  explicit FileWriteError(const std::string& message) : std::runtime_error(message) {}
};

void write_file_atomically(const std::filesystem::path& path, std::span<const std::byte> bytes);
void write_file_atomically(const std::filesystem::path& path, std::string_view text);
// The pieces, in order, as one file: a payload held in several buffers is written without
// first being copied into one.
void write_pieces_atomically(const std::filesystem::path& path,
                             std::span<const std::span<const std::byte>> pieces);

// True when file_name (a name, not a path) has the pattern of write_file_atomically's
// temporaries: "." + a non-empty name + ".tmp-" + digits + "-" + digits.
bool is_leftover_temporary(std::string_view file_name);

// Deletes the regular files directly in dir whose names are leftover temporaries and returns
// how many it deleted. A missing dir holds none. Any writer's temporaries go, so it must run
// before, not while, something writes into dir (the commands call it before they start).
int remove_leftover_temporaries(const std::filesystem::path& dir);

}  // namespace formation
