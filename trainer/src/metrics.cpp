#include "formation/trainer/metrics.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "formation/core/atomic_file.h"
#include "formation/trainer/errors.h"
#include "json_fields.h"
#include "json_text.h"

namespace formation::trainer {

std::string to_json(const MetricsLine& m) { return json_text(nlohmann::ordered_json(m)); }

std::string metrics_lines_through(const std::filesystem::path& path, std::int64_t last_iteration) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return {};
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    throw UsageError(path.string() + ": cannot read (valid: the metrics.jsonl of formation train)");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return metrics_lines_through(buffer.str(), path.string(), last_iteration);
}

std::string metrics_lines_through(std::string_view text, const std::string& name,
                                  std::int64_t last_iteration) {
  const std::string valid =
      " (valid: one JSON object per line with a non-negative integer \"iteration\", as "
      "formation train writes)";
  std::string kept;
  std::size_t pos = 0;
  for (std::int64_t number = 1;; ++number) {
    const std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos)
      break;  // nothing left, or a torn last line (killed mid-write)
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    const std::string where = name + ":" + std::to_string(number) + ": ";
    nlohmann::json object;
    try {
      object = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      // nlohmann's message after its "[json.exception.parse_error.101] parse error at line 1, "
      // (the line is the file's, named above): "column 1: syntax error ...".
      std::string what = e.what();
      if (const std::size_t at = what.find("column "); at != std::string::npos) {
        what = what.substr(at);
      }
      throw UsageError(where + "not JSON, " + what + valid);
    }
    // nlohmann reads every non-negative integer as unsigned.
    const auto iteration = object.is_object() ? object.find("iteration") : object.end();
    if (iteration == object.end() || !iteration->is_number_unsigned()) {
      throw UsageError(where + "no non-negative integer \"iteration\"" + valid);
    }
    if (iteration->get<std::uint64_t>() <= static_cast<std::uint64_t>(last_iteration)) {
      kept += line;
      kept += '\n';
    }
  }
  return kept;
}

MetricsWriter::MetricsWriter(const std::filesystem::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw std::runtime_error(path.string() + ": cannot open for appending (" +
                             std::strerror(errno) + ")");
  }
}

MetricsWriter::~MetricsWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void MetricsWriter::append(const MetricsLine& line) {
  const std::string text = to_json(line) + "\n";
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t w = ::write(fd_, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw FileWriteError(path_.string() +
                           ": cannot write: write failed: " + std::strerror(errno));
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
}

}  // namespace formation::trainer
