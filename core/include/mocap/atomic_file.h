// Atomic output: write to a temporary name beside the target, then rename over it, so a
// reader never sees a half-written file (a crash or a full disk leaves the old file or none).
#pragma once

#include <filesystem>
#include <functional>
#include <string_view>

namespace mocap {

/// Calls `write(tmp)` to produce the file at a temporary path in the same folder, then renames
/// it to `target`. On any failure the temporary is removed and mocap::Error names `target`.
void write_atomically(const std::filesystem::path& target,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Writes `contents` to `target` atomically (checks every write and the final flush).
void write_text_atomically(const std::filesystem::path& target, std::string_view contents);

}  // namespace mocap
