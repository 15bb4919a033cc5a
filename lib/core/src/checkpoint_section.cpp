#include "formation/core/checkpoint_section.h"

#include <cereal/archives/portable_binary.hpp>

#include <istream>
#include <ostream>
#include <streambuf>

namespace formation {
namespace {

// ---- in-memory streams for cereal --------------------------------------------------------------

// Appends everything written to a byte vector.
class AppendBuf : public std::streambuf {
 public:
  explicit AppendBuf(std::vector<char>& out) : out_(out) {}

 protected:
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    out_.insert(out_.end(), s, s + n);
    return n;
  }
  int_type overflow(int_type ch) override {
    if (!traits_type::eq_int_type(ch, traits_type::eof()))
      out_.push_back(traits_type::to_char_type(ch));
    return traits_type::not_eof(ch);
  }

 private:
  std::vector<char>& out_;
};

// Reads from a fixed byte range; the bytes left are egptr() - gptr().
class SpanBuf : public std::streambuf {
 public:
  explicit SpanBuf(std::span<const char> bytes) {
    char* begin = const_cast<char*>(bytes.data());  // the get area is never written
    setg(begin, begin, begin + bytes.size());
  }
  std::uint64_t remaining() const { return static_cast<std::uint64_t>(egptr() - gptr()); }
};

}  // namespace

// ---- SectionWriter -----------------------------------------------------------------------------

SectionWriter::SectionWriter(std::vector<char>& out)
    : out_(out),
      buf_(std::make_unique<AppendBuf>(out)),
      stream_(std::make_unique<std::ostream>(buf_.get())),
      archive_(std::make_unique<cereal::PortableBinaryOutputArchive>(
          *stream_, cereal::PortableBinaryOutputArchive::Options::LittleEndian())) {}

SectionWriter::~SectionWriter() = default;

void SectionWriter::write_bytes_(const void* data, std::size_t bytes, std::size_t element_size) {
  if (bytes == 0) return;
  const auto n = static_cast<std::streamsize>(bytes);
  switch (element_size) {
    case 1:
      archive_->saveBinary<1>(data, n);
      break;
    case 2:
      archive_->saveBinary<2>(data, n);
      break;
    case 4:
      archive_->saveBinary<4>(data, n);
      break;
    case 8:
      archive_->saveBinary<8>(data, n);
      break;
    default:
      throw std::logic_error("SectionWriter: unsupported element size");
  }
}

void SectionWriter::write_u64_(std::uint64_t x) { write_bytes_(&x, sizeof x, sizeof x); }

void SectionWriter::string(std::string_view s) {
  write_u64_(s.size());
  write_bytes_(s.data(), s.size(), 1);
}

void SectionWriter::matrix(const Eigen::Ref<const Eigen::MatrixXf>& m) {
  write_u64_(static_cast<std::uint64_t>(m.rows()));
  write_u64_(static_cast<std::uint64_t>(m.cols()));
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    write_bytes_(m.col(c).data(), static_cast<std::size_t>(m.rows()) * sizeof(float),
                 sizeof(float));
  }
}

void SectionWriter::vector(const Eigen::Ref<const Eigen::VectorXf>& v) {
  values<float>(std::span<const float>(v.data(), static_cast<std::size_t>(v.size())));
}

// ---- SectionReader -----------------------------------------------------------------------------

SectionReader::SectionReader(std::span<const char> bytes, std::string context)
    : context_(std::move(context)),
      buf_(std::make_unique<SpanBuf>(bytes)),
      stream_(std::make_unique<std::istream>(buf_.get())) {
  if (bytes.empty()) fail("section is empty", "at least cereal's 1-byte endianness flag");
  const auto flag = static_cast<unsigned char>(bytes[0]);
  if (flag > 1) fail("endianness flag is " + std::to_string(flag), "0 or 1");
  archive_ = std::make_unique<cereal::PortableBinaryInputArchive>(*stream_);
}

SectionReader::~SectionReader() = default;

std::uint64_t SectionReader::remaining() const {
  return static_cast<const SpanBuf*>(buf_.get())->remaining();
}

void SectionReader::fail(std::string_view what, std::string_view expected) const {
  throw CheckpointError(context_ + ": " + std::string(what) + " (" + std::string(expected) + ")");
}

void SectionReader::read_bytes_(void* data, std::size_t bytes, std::size_t element_size) {
  if (bytes > remaining()) {
    fail("truncated: " + std::to_string(bytes) + " bytes needed",
         std::to_string(remaining()) + " bytes left in the section");
  }
  if (bytes == 0) return;
  const auto n = static_cast<std::streamsize>(bytes);
  switch (element_size) {
    case 1:
      archive_->loadBinary<1>(data, n);
      break;
    case 2:
      archive_->loadBinary<2>(data, n);
      break;
    case 4:
      archive_->loadBinary<4>(data, n);
      break;
    case 8:
      archive_->loadBinary<8>(data, n);
      break;
    default:
      throw std::logic_error("SectionReader: unsupported element size");
  }
}

std::uint64_t SectionReader::read_u64_() {
  std::uint64_t x = 0;
  read_bytes_(&x, sizeof x, sizeof x);
  return x;
}

std::uint64_t SectionReader::length(std::size_t element_size, std::uint64_t max_count,
                                    std::string_view what) {
  const std::uint64_t n = read_u64_();
  if (n > max_count) {
    fail(std::string(what) + " has length " + std::to_string(n),
         "at most " + std::to_string(max_count));
  }
  if (element_size > 0 && n > remaining() / element_size) {
    fail(std::string(what) + " has length " + std::to_string(n) + " of " +
             std::to_string(element_size) + "-byte elements",
         "at most " + std::to_string(remaining() / element_size) + " fit in the " +
             std::to_string(remaining()) + " bytes left");
  }
  return n;
}

std::string SectionReader::string(std::size_t max_size, std::string_view what) {
  const std::uint64_t n = length(1, max_size, what);
  std::string s(static_cast<std::size_t>(n), '\0');
  read_bytes_(s.data(), s.size(), 1);
  return s;
}

void SectionReader::matrix(Eigen::MatrixXf& m, std::int64_t max_rows, std::int64_t max_cols,
                           std::string_view what) {
  const std::uint64_t rows = read_u64_();
  const std::uint64_t cols = read_u64_();
  if (rows > static_cast<std::uint64_t>(max_rows) || cols > static_cast<std::uint64_t>(max_cols)) {
    fail(std::string(what) + " is " + std::to_string(rows) + "x" + std::to_string(cols),
         "at most " + std::to_string(max_rows) + "x" + std::to_string(max_cols));
  }
  // rows, cols <= max (int64), so rows*cols cannot overflow for the bounds callers pass (< 2^31).
  const std::uint64_t count = rows * cols;
  if (rows != 0 && count / rows != cols) fail(std::string(what) + " size overflows", "sane shape");
  if (count > remaining() / sizeof(float)) {
    fail(std::string(what) + " is " + std::to_string(rows) + "x" + std::to_string(cols),
         "at most " + std::to_string(remaining() / sizeof(float)) + " floats left in the section");
  }
  m.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  read_bytes_(m.data(), static_cast<std::size_t>(count) * sizeof(float), sizeof(float));
}

void SectionReader::matrix_exact(Eigen::Ref<Eigen::MatrixXf> m, std::string_view what) {
  const std::uint64_t rows = read_u64_();
  const std::uint64_t cols = read_u64_();
  if (rows != static_cast<std::uint64_t>(m.rows()) ||
      cols != static_cast<std::uint64_t>(m.cols())) {
    fail(std::string(what) + " is " + std::to_string(rows) + "x" + std::to_string(cols),
         "expected " + std::to_string(m.rows()) + "x" + std::to_string(m.cols()));
  }
  for (Eigen::Index c = 0; c < m.cols(); ++c) {
    read_bytes_(m.col(c).data(), static_cast<std::size_t>(m.rows()) * sizeof(float), sizeof(float));
  }
}

void SectionReader::vector(Eigen::VectorXf& v, std::int64_t max_size, std::string_view what) {
  const std::uint64_t n = length(sizeof(float), static_cast<std::uint64_t>(max_size), what);
  v.resize(static_cast<Eigen::Index>(n));
  read_bytes_(v.data(), static_cast<std::size_t>(n) * sizeof(float), sizeof(float));
}

void SectionReader::vector_exact(Eigen::Ref<Eigen::VectorXf> v, std::string_view what) {
  values_exact<float>(std::span<float>(v.data(), static_cast<std::size_t>(v.size())), what);
}

}  // namespace formation
