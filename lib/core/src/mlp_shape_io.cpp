#include "formation/core/mlp_shape_io.h"

#include <string>

namespace formation {

void write_mlp_shape(SectionWriter& writer, const MlpShape& shape) { writer.object(shape); }

MlpShape read_mlp_shape(SectionReader& reader) {
  MlpShape shape;
  reader.object(shape);
  for (Activation a : shape.activations) {
    const auto code = static_cast<std::uint8_t>(a);
    if (code > 2)
      reader.fail("activation code " + std::to_string(code), "0 linear, 1 relu, 2 tanh");
  }
  return shape;
}

}  // namespace formation
