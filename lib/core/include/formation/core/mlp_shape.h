// The shape of a multilayer perceptron and the layout of its flat parameter vector: the one
// contract shared by training (formation::lib), the actor export and inference on the robots.
//
// Samples are rows: a layer maps X (batch x in) to act(X * W + 1 b^T), W is (in x out) stored
// column-major, b has `out` entries. Layer l's parameters start at param_offset(shape, l): first
// W (in*out floats), then b (out floats). Environments write observations as (batch x features)
// column-major, so a block of formations maps straight onto X without a copy.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace formation {

enum class Activation : std::uint8_t { linear = 0, relu = 1, tanh = 2 };

struct MlpShape {
  std::vector<int> sizes;               // layer widths, input first: {in, h1, ..., out}
  std::vector<Activation> activations;  // one per layer: sizes.size() - 1 entries

  int num_layers() const { return static_cast<int>(activations.size()); }
  int input_size() const { return sizes.front(); }
  int output_size() const { return sizes.back(); }
};

inline std::int64_t layer_param_count(const MlpShape& shape, int layer) {
  const std::int64_t in = shape.sizes[static_cast<std::size_t>(layer)];
  const std::int64_t out = shape.sizes[static_cast<std::size_t>(layer) + 1];
  return in * out + out;
}

inline std::int64_t param_offset(const MlpShape& shape, int layer) {
  std::int64_t offset = 0;
  for (int l = 0; l < layer; ++l) offset += layer_param_count(shape, l);
  return offset;
}

inline std::int64_t param_count(const MlpShape& shape) {
  return param_offset(shape, shape.num_layers());
}

// Throws std::invalid_argument naming what is wrong.
inline void validate(const MlpShape& shape) {
  if (shape.sizes.size() < 2) throw std::invalid_argument("mlp: needs at least an input and an output size");
  if (shape.activations.size() + 1 != shape.sizes.size()) {
    throw std::invalid_argument("mlp: " + std::to_string(shape.activations.size()) +
                                " activations for " + std::to_string(shape.sizes.size() - 1) +
                                " layers");
  }
  for (int s : shape.sizes) {
    if (s < 1 || s > 65536) {
      throw std::invalid_argument("mlp: layer size " + std::to_string(s) +
                                  " is outside the valid range 1..65536");
    }
  }
  for (Activation a : shape.activations) {
    if (static_cast<std::uint8_t>(a) > 2) throw std::invalid_argument("mlp: unknown activation");
  }
}

}  // namespace formation
