#pragma once
// The files one command reads and the files it will write, checked before anything is
// written: an output may never be one of the inputs (the scene, its volume and data file,
// its transfer function, camera path or rig), and two outputs of one run may never be the
// same file. Paths are compared as the files they name, through symbolic links and hard
// links, so `-o scene.json`, `-o ./link-to-scene.json` and `--slice vol` beside a
// MetaImage's vol.raw are all caught (docs/reliability.md).

#include <filesystem>
#include <string>
#include <vector>

namespace keylight {

struct Scene;

class CommandFiles {
 public:
  // role: what the file is to the user, "the scene", "the transfer function".
  void addInput(const std::filesystem::path& file, std::string role);
  // The scene file and every file it was read from, and its volume's files (volumeFiles).
  void addScene(const Scene& scene);
  // role: the option that names it ("-o", "--landscape") or the file's part in an output
  // folder ("OUT/lightpath.json").
  void addOutput(const std::filesystem::path& file, std::string role);
  // A folder the command writes into as it likes (frames, a cache): no input may lie in it.
  void addOutputFolder(const std::filesystem::path& folder, std::string role);

  // Throws std::runtime_error "OUT: refusing to write ROLE: it is INPUT_ROLE, an input of
  // this command", "OUT: ROLE and ROLE2 are the same file", or "OUT: cannot write ROLE"
  // when a folder stands where a file goes, or a file where a folder goes.
  void check() const;

 private:
  struct Entry {
    std::filesystem::path file;
    std::string role;
    bool folder = false;
  };
  std::vector<Entry> inputs_, outputs_;
};

// Whether two paths name the same file: the same inode where both exist, else the same
// absolute path once the existing part of each is resolved through its links.
bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b);

}  // namespace keylight
