#include <keylight/render/command_files.h>

#include <keylight/render/scene.h>
#include <keylight/render/volume_io.h>

#include <stdexcept>

namespace keylight {

namespace fs = std::filesystem;

bool sameFile(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) {
    const bool same = fs::equivalent(a, b, ec);
    if (!ec) return same;
  }
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ec), ec);
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, ec), ec);
  return !ca.empty() && ca == cb;
}

void CommandFiles::addInput(const fs::path& file, std::string role) {
  if (!file.empty()) inputs_.push_back({file, std::move(role)});
}

void CommandFiles::addScene(const Scene& scene) {
  addInput(scene.file, "the scene");
  for (const auto& [file, role] : scene.files) addInput(file, role);
  const std::vector<fs::path> volume = volumeFiles(scene.volume_path);
  for (std::size_t k = 0; k < volume.size(); ++k) addInput(volume[k], k == 0 ? "the volume" : "the volume's data file");
}

void CommandFiles::addOutput(const fs::path& file, std::string role) {
  if (!file.empty()) outputs_.push_back({file, std::move(role)});
}

void CommandFiles::addOutputFolder(const fs::path& folder, std::string role) {
  if (!folder.empty()) outputs_.push_back({folder, std::move(role), true});
}

namespace {
// Whether `file` lies inside `folder` (at any depth), through links.
bool inside(const fs::path& file, const fs::path& folder) {
  std::error_code ec;
  const fs::path f = fs::weakly_canonical(fs::absolute(file, ec), ec);
  const fs::path d = fs::weakly_canonical(fs::absolute(folder, ec), ec);
  if (f.empty() || d.empty()) return false;
  auto fi = f.begin();
  for (auto di = d.begin(); di != d.end(); ++di, ++fi) {
    if (di->empty()) continue;  // the trailing "" of a path ending in '/'
    if (fi == f.end() || *fi != *di) return false;
  }
  return true;
}
}  // namespace

void CommandFiles::check() const {
  for (std::size_t k = 0; k < outputs_.size(); ++k) {
    const Entry& out = outputs_[k];
    // What is in the way now would stop the command after its work, not before.
    std::error_code ec;
    if (out.folder && fs::exists(out.file, ec) && !fs::is_directory(out.file, ec))
      throw std::runtime_error(out.file.string() + ": cannot write " + out.role + ": it exists and is not a folder");
    if (!out.folder && fs::is_directory(out.file, ec))
      throw std::runtime_error(out.file.string() + ": cannot write " + out.role + ": it is a folder");
    for (const Entry& in : inputs_) {
      if (out.folder && inside(in.file, out.file))
        throw std::runtime_error(out.file.string() + ": refusing to write into " + out.role + ": it holds " + in.role +
                                 " (" + in.file.string() + "), an input of this command");
    }
    if (out.folder) continue;
    for (const Entry& in : inputs_)
      if (sameFile(out.file, in.file))
        throw std::runtime_error(out.file.string() + ": refusing to write " + out.role + ": it is " + in.role + " (" +
                                 in.file.string() + "), an input of this command");
    for (std::size_t j = 0; j < k; ++j)
      if (sameFile(out.file, outputs_[j].file))
        throw std::runtime_error(out.file.string() + ": " + outputs_[j].role + " and " + out.role +
                                 " are the same file");
  }
}

}  // namespace keylight
