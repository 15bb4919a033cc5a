#include "formation/core/mlp_shape_io.h"

#include <string>

namespace formation {

void write_mlp_shape(SectionWriter& writer, const MlpShape& shape) {
  writer.values<int>(shape.sizes);
  writer.value(static_cast<std::uint64_t>(shape.activations.size()));
  for (Activation a : shape.activations) writer.value(a);
}

MlpShape read_mlp_shape(SectionReader& reader) {
  MlpShape shape;
  reader.values<int>(shape.sizes, mlp_shape_max_layers + 1, "layer sizes");
  const std::uint64_t n = reader.length(1, mlp_shape_max_layers, "activations");
  shape.activations.resize(static_cast<std::size_t>(n));
  for (Activation& a : shape.activations) {
    const auto code = reader.value<std::uint8_t>();
    if (code > 2)
      reader.fail("activation code " + std::to_string(code), "0 linear, 1 relu, 2 tanh");
    a = static_cast<Activation>(code);
  }
  return shape;
}

}  // namespace formation
