// One section of a checkpoint file (checkpoint_file.h frames and checks the file around it): a
// cereal PortableBinary archive, little endian, starting with cereal's endianness byte.
// SectionWriter appends values to it; SectionReader reads them back from verified bytes in
// memory. A section must be consumed exactly.
//
// Structured payloads (shapes, configs, counters) are plain structs with a cereal serialize()
// beside them or in their io file, written with SectionWriter::object and read with
// SectionReader::object:
//
//   template <class Archive>
//   void serialize(Archive& ar, TrainCounters& c) {
//     ar(c.iteration, c.env_steps, c.episodes, c.updates);
//   }
//   w.object(counters);  // cereal's PortableBinaryOutputArchive
//   r.object(counters);  // the same serialize() through SectionInputArchive
//
// cereal validates nothing: its input archive resizes a vector or a string to whatever length
// the bytes claim. So the reader never hands the bytes to it. SectionReader::object runs
// serialize() with SectionInputArchive, which
//   - reads every scalar through SectionReader::value: checked against the bytes left, a bool 0
//     or 1; an enum goes through cereal's load_minimal as its underlying type (check its range
//     after reading);
//   - has no loader for cereal's size tags, so a std::vector or std::string member does not
//     compile on the reading side. Such a member is wrapped in bounded(member, max, "name"): the
//     writer encodes it as cereal encodes the container (a u64 count, then the elements), the
//     reader checks the count against `max` and against the bytes left before it resizes.
// A struct of arithmetic and enum members can therefore allocate nothing while it is read, and a
// short section fails at its first missing field ("truncated: 8 bytes needed"), so such a struct
// needs no size check of its own up front. A payload's version goes before its struct, read with
// value() and checked first, so a file of another version is named as such before its fields are
// parsed. The writer also takes plain std::string, std::vector and std::map (cereal's encodings);
// their reader reads them element by element through the checked calls below.
//
// The bulk path (values, values_exact, floats, matrix, vector) is for large arrays: weights, Adam
// moments, replay columns, the env state. They are read into memory the config has already sized,
// often a slice of a larger array (a replay chunk of a column), and values_exact checks the exact
// count and allocates nothing, which cereal's vector loader cannot do. The bytes are the same as
// cereal's encoding of a vector of arithmetic values: a u64 count, then the elements.
//
// Every length prefix SectionReader reads is checked against the bytes left in the section (and
// a caller-given maximum) before anything is allocated.
#pragma once

#include <cereal/archives/portable_binary.hpp>
#include <cereal/cereal.hpp>
#include <cereal/types/map.hpp>
#include <cereal/types/string.hpp>
#include <cereal/types/vector.hpp>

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
#include <utility>
#include <vector>

// The format stores an int in 4 bytes and every length as a u64, cereal's size type.
static_assert(sizeof(int) == 4, "checkpoint sections store int as 4 bytes");
static_assert(std::is_same_v<cereal::size_type, std::uint64_t>,
              "checkpoint sections store lengths as cereal's default u64 size type");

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
  // Values cereal can serialize, in order, through the section's archive: arithmetic values,
  // enums, std::string, std::vector, std::map, structs with serialize(), bounded() members.
  template <class... T>
  void object(const T&... xs) {
    (*archive_)(xs...);
  }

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
  // What SectionWriter::object wrote, through the same serialize() functions run by
  // SectionInputArchive: arithmetic values, enums, structs, bounded() vectors and strings.
  template <class... T>
  void object(T&&... xs);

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

// ---- reading cereal serialize() functions -------------------------------------------------------

// The input archive of SectionReader::object (see the file comment): every scalar through
// SectionReader::value, containers only through bounded().
class SectionInputArchive
    : public cereal::InputArchive<SectionInputArchive, cereal::AllowEmptyClassElision> {
 public:
  explicit SectionInputArchive(SectionReader& reader)
      : cereal::InputArchive<SectionInputArchive, cereal::AllowEmptyClassElision>(this),
        reader_(reader) {}
  SectionReader& reader() { return reader_; }

 private:
  SectionReader& reader_;
};

template <class T>
std::enable_if_t<std::is_arithmetic_v<T>> CEREAL_LOAD_FUNCTION_NAME(SectionInputArchive& ar, T& x) {
  ar.reader().value(x);
}

// A std::string, or a std::vector of arithmetic or enum values, whose length the reader checks:
// at most max_count elements, and no more than the bytes left in the section hold. `what` names
// the member in messages.
template <class C>
struct Bounded {
  C& items;
  std::uint64_t max_count;
  std::string_view what;
};

template <class C>
Bounded<C> bounded(C& items, std::uint64_t max_count, std::string_view what) {
  return {items, max_count, what};
}

// Written exactly as cereal writes the container itself.
template <class Archive, class C>
void CEREAL_SAVE_FUNCTION_NAME(Archive& ar, const Bounded<C>& b) {
  ar(b.items);
}

template <class C>
void CEREAL_LOAD_FUNCTION_NAME(SectionInputArchive& ar, Bounded<C>& b) {
  SectionReader& reader = ar.reader();
  if constexpr (std::is_same_v<C, std::string>) {
    b.items = reader.string(b.max_count, b.what);
  } else {
    using T = typename C::value_type;
    static_assert(std::is_same_v<C, std::vector<T>> && !std::is_same_v<T, bool> &&
                      (std::is_arithmetic_v<T> || std::is_enum_v<T>),
                  "bounded(): a std::string or a std::vector of arithmetic or enum values");
    if constexpr (std::is_arithmetic_v<T>) {
      reader.values<T>(b.items, b.max_count, b.what);
    } else {
      const std::uint64_t n = reader.length(sizeof(T), b.max_count, b.what);
      b.items.resize(static_cast<std::size_t>(n));
      for (T& x : b.items) ar(x);
    }
  }
}

template <class... T>
void SectionReader::object(T&&... xs) {
  SectionInputArchive archive(*this);
  archive(std::forward<T>(xs)...);
}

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

// cereal reads an enum through load_minimal, which looks up the output archive that belongs to
// an input archive. This is half of CEREAL_SETUP_ARCHIVE_TRAITS: the other half would map
// PortableBinaryOutputArchive back to this archive, and cereal maps it to its own.
namespace cereal::traits::detail {
template <>
struct get_output_from_input<formation::SectionInputArchive> {
  using type = cereal::PortableBinaryOutputArchive;
};
}  // namespace cereal::traits::detail
