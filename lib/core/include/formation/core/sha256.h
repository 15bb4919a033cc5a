// SHA-256 (OpenSSL's libcrypto) of byte ranges and files, as lowercase hex.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>

namespace formation {

std::string sha256_hex(std::span<const std::byte> bytes);
// Throws std::runtime_error naming the file when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& path);

}  // namespace formation
