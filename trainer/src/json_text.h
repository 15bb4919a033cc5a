// How every JSON output of `formation` is written: nlohmann's ordered_json, so the keys come out
// in the order the code inserts them and the bytes of one result are always the same. Numbers are
// printed in the shortest form that reads back to the same double; NaN and infinities, which JSON
// lacks (a diverged run's figure), become null. Private to the trainer (nlohmann is linked
// PRIVATE), hence beside the sources and not under include/.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace formation::trainer {

// indent -1: one line; otherwise pretty-printed with that many spaces. Bytes that are not UTF-8
// (a file path can hold any) are written as U+FFFD instead of failing the whole output.
inline std::string json_text(const nlohmann::ordered_json& value, int indent = -1) {
  return value.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

}  // namespace formation::trainer
