// MlpShape in checkpoint sections: layer sizes (u64 count, then i32 each), activations (u64
// count, then u8 each), cereal's encoding of its two vectors. The reader bounds both counts (at
// most max_layers + 1 sizes) and checks the activation codes; call validate(MlpShape) afterwards
// for the full check.
#pragma once

#include "formation/core/checkpoint_section.h"
#include "formation/core/mlp_shape.h"

namespace formation {

inline constexpr std::size_t mlp_shape_max_layers = 63;

template <class Archive>
void serialize(Archive& ar, MlpShape& shape) {
  ar(bounded(shape.sizes, mlp_shape_max_layers + 1, "layer sizes"),
     bounded(shape.activations, mlp_shape_max_layers, "activations"));
}

void write_mlp_shape(SectionWriter& writer, const MlpShape& shape);
MlpShape read_mlp_shape(SectionReader& reader);

}  // namespace formation
