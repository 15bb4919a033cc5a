// One section of a checkpoint file (checkpoint_file.h frames and checks the file around it): a
// cereal PortableBinary archive, little endian, starting with cereal's endianness byte.
// SectionWriter appends values to it; SectionReader reads them back from verified bytes in
// memory, and every length prefix it reads is checked against the bytes left in the section (and
// a caller-given maximum) before anything is allocated. A section must be consumed exactly.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace cereal {
class PortableBinaryOutputArchive;
class PortableBinaryInputArchive;
}  // namespace cereal

namespace formation {

// Every problem with a checkpoint file: what() is one line,
// "<path>: <what is wrong> (<valid range or expected value>)".
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Serializes values into one section (a cereal portable binary archive over a byte vector).
class SectionWriter {
 public:
  explicit SectionWriter(std::vector<char>& out);
  ~SectionWriter();
  SectionWriter(const SectionWriter&) = delete;
  SectionWriter& operator=(const SectionWriter&) = delete;

  // One arithmetic value (bool, integers, float, double) or an enum (as its underlying type).
  template <class T>
  void value(const T& x);
  // A length prefix (u64) then the elements: strings, arrays of arithmetic values.
  void string(std::string_view s);
  template <class T>
  void values(std::span<const T> xs);  // arithmetic T
  void floats(std::span<const float> xs) { values<float>(xs); }
  // Eigen: rows and cols (u64 each) then the coefficients column-major.
  void matrix(const Eigen::Ref<const Eigen::MatrixXf>& m);
  void vector(const Eigen::Ref<const Eigen::VectorXf>& v);

 private:
  void write_bytes_(const void* data, std::size_t bytes, std::size_t element_size);
  void write_u64_(std::uint64_t x);
  std::vector<char>& out_;
  std::unique_ptr<std::streambuf> buf_;
  std::unique_ptr<std::ostream> stream_;
  std::unique_ptr<cereal::PortableBinaryOutputArchive> archive_;
};

// Reads one section from memory. Every length prefix is checked before anything is resized:
// against the bytes left in the section and against the caller's maximum. Errors throw
// CheckpointError "<path>: section '<name>': <what> (<expected>)".
class SectionReader {
 public:
  SectionReader(std::span<const char> bytes, std::string context);
  ~SectionReader();
  SectionReader(const SectionReader&) = delete;
  SectionReader& operator=(const SectionReader&) = delete;

  template <class T>
  void value(T& x);  // arithmetic or enum
  template <class T>
  T value() {
    T x{};
    value(x);
    return x;
  }
  // `what` names the field in error messages.
  std::string string(std::size_t max_size, std::string_view what);
  // Any length up to max_count elements.
  template <class T>
  void values(std::vector<T>& out, std::size_t max_count, std::string_view what);
  // Exactly out.size() elements, read into existing memory (no allocation).
  template <class T>
  void values_exact(std::span<T> out, std::string_view what);
  void floats(std::vector<float>& out, std::size_t max_count, std::string_view what) {
    values<float>(out, max_count, what);
  }
  // Matrix of any shape within the bounds, or (exact) of the given shape.
  void matrix(Eigen::MatrixXf& m, std::int64_t max_rows, std::int64_t max_cols,
              std::string_view what);
  void matrix_exact(Eigen::Ref<Eigen::MatrixXf> m, std::string_view what);
  void vector(Eigen::VectorXf& v, std::int64_t max_size, std::string_view what);
  void vector_exact(Eigen::Ref<Eigen::VectorXf> v, std::string_view what);

  // Reads a length prefix and checks it: <= max_count and count*element_size <= remaining().
  std::uint64_t length(std::size_t element_size, std::uint64_t max_count, std::string_view what);

  std::uint64_t remaining() const;
  const std::string& context() const { return context_; }
  // Throws CheckpointError "<context>: <what> (<expected>)".
  [[noreturn]] void fail(std::string_view what, std::string_view expected) const;

 private:
  void read_bytes_(void* data, std::size_t bytes, std::size_t element_size);
  std::uint64_t read_u64_();
  std::string context_;
  std::unique_ptr<std::streambuf> buf_;
  std::unique_ptr<std::istream> stream_;
  std::unique_ptr<cereal::PortableBinaryInputArchive> archive_;
};

// ---- templates ---------------------------------------------------------------------------------

template <class T>
void SectionWriter::value(const T& x) {
  if constexpr (std::is_enum_v<T>) {
    const auto u = static_cast<std::underlying_type_t<T>>(x);
    value(u);
  } else {
    static_assert(std::is_arithmetic_v<T>, "SectionWriter::value: arithmetic or enum types only");
    write_bytes_(&x, sizeof(T), sizeof(T));
  }
}

template <class T>
void SectionWriter::values(std::span<const T> xs) {
  static_assert(std::is_arithmetic_v<T>, "SectionWriter::values: arithmetic types only");
  write_u64_(xs.size());
  write_bytes_(xs.data(), xs.size_bytes(), sizeof(T));
}

template <class T>
void SectionReader::value(T& x) {
  if constexpr (std::is_enum_v<T>) {
    std::underlying_type_t<T> u{};
    value(u);
    x = static_cast<T>(u);
  } else if constexpr (std::is_same_v<T, bool>) {
    std::uint8_t b = 0;
    read_bytes_(&b, 1, 1);
    if (b > 1) fail("bool value " + std::to_string(b), "0 or 1");
    x = b != 0;
  } else {
    static_assert(std::is_arithmetic_v<T>, "SectionReader::value: arithmetic or enum types only");
    read_bytes_(&x, sizeof(T), sizeof(T));
  }
}

template <class T>
void SectionReader::values(std::vector<T>& out, std::size_t max_count, std::string_view what) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "SectionReader::values: arithmetic types only");
  const std::uint64_t n = length(sizeof(T), max_count, what);
  out.resize(static_cast<std::size_t>(n));
  read_bytes_(out.data(), static_cast<std::size_t>(n) * sizeof(T), sizeof(T));
}

template <class T>
void SectionReader::values_exact(std::span<T> out, std::string_view what) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "SectionReader::values_exact: arithmetic types only");
  const std::uint64_t n = length(sizeof(T), std::numeric_limits<std::uint64_t>::max(), what);
  if (n != out.size()) {
    fail(std::string(what) + " has " + std::to_string(n) + " elements",
         "expected " + std::to_string(out.size()));
  }
  read_bytes_(out.data(), out.size_bytes(), sizeof(T));
}
}  // namespace formation
