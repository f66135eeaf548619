#pragma once
// Every JSON file Keylight reads (scenes, transfer functions, rigs, camera paths, light
// paths, search-volume headers) goes through one reader, so that each failure is one
// "FILE: problem" line: a missing file, a folder, a file too large to be a settings file,
// malformed JSON, or a number JSON allows but a double cannot hold (1e400).

#include <nlohmann/json.hpp>

#include <cstddef>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>

namespace keylight {

// The largest JSON file read (bytes): far above any scene or light path (a 10,000-frame
// light path is about 10 MB), far below what reading it would cost in memory.
inline constexpr std::size_t kMaxJsonFileBytes = std::size_t{256} << 20;

// Throws std::runtime_error "FILE: cannot open WHAT (why)" or "FILE: not valid JSON: why".
nlohmann::json readJsonFile(const std::filesystem::path& file, std::string_view what);

// A JSON library error as the user reads it: its what() without the
// "[json.exception.type_error.302] " tag.
std::string jsonErrorText(const std::exception& e);

// The same for JSON text already in memory, `source` naming it in the message.
nlohmann::json parseJsonText(std::string_view text, std::string_view source);

}  // namespace keylight
