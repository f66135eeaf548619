#include <keylight/camera_paths/json_file.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace keylight {

namespace fs = std::filesystem;

namespace {
[[noreturn]] void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}
}  // namespace

std::string jsonErrorText(const std::exception& e) {
  // nlohmann's what() starts with "[json.exception.parse_error.101] "; the user needs the rest.
  const std::string s = e.what();
  if (s.rfind("[json.exception.", 0) == 0) {
    const auto end = s.find("] ");
    if (end != std::string::npos) return s.substr(end + 2);
  }
  return s;
}

nlohmann::json parseJsonText(std::string_view text, std::string_view source) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string(source) + ": not valid JSON: " + jsonErrorText(e));
  }
}

nlohmann::json readJsonFile(const fs::path& file, std::string_view what) {
  const std::string open = "cannot open " + std::string(what);
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (ec || !fs::exists(status)) fail(file, open + " (no such file)");
  if (fs::is_directory(status)) fail(file, open + " (it is a folder)");
  if (!fs::is_regular_file(status)) fail(file, open + " (not a regular file)");
  const auto size = fs::file_size(file, ec);
  if (ec) fail(file, open + " (" + ec.message() + ")");
  if (size > kMaxJsonFileBytes)
    fail(file, open + ": " + std::to_string(size >> 20) + " MiB is more than a JSON settings file can be (" +
                   std::to_string(kMaxJsonFileBytes >> 20) + " MiB)");
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file, open + " (" + std::strerror(errno) + ")");
  std::string text(size, '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::size_t>(in.gcount()) != size) fail(file, open + " (read failed)");
  return parseJsonText(text, file.string());
}

}  // namespace keylight
