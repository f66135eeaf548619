#pragma once
// Output files are written to a temporary name in the destination folder and renamed
// into place only once complete, so a failed run never leaves a half-written file.

#include <filesystem>
#include <functional>
#include <string>

namespace keylight {

// Calls write(temporary_path) with a temporary path in file's folder that keeps file's
// extension (so format-by-extension writers still work), then renames it to file. If
// write throws, the temporary file is removed and the exception propagates. Throws
// std::runtime_error "FILE: cannot write ..." when the folder is missing or unwritable.
void writeFileAtomically(const std::filesystem::path& file,
                         const std::function<void(const std::filesystem::path&)>& write);

// writeFileAtomically of text as it is (binary mode); throws "FILE: cannot write".
void writeTextFileAtomically(const std::filesystem::path& file, const std::string& text);

// Removes the temporaries writeFileAtomically left in folder (not below it) when the
// process writing them was killed: those named by a process of this machine that no
// longer runs. Only for a folder no process of another machine is writing into now.
// Returns how many it removed; never throws.
int removeStaleTemporaries(const std::filesystem::path& folder);

// Removes the file if it exists; never throws.
void removeQuietly(const std::filesystem::path& file);

}  // namespace keylight
