// The boundary of every tool: exceptions become a message and an exit code, never an abort.
#pragma once

#include <filesystem>
#include <functional>

namespace mocap::pipeline {

/// Exit codes shared by the tools.
enum Exit : int { kOk = 0, kBadInput = 1, kUsage = 2, kInterrupted = 130 };

/// Runs `body`, printing "<tool>: error: ..." for mocap::Error (exit 1) and for any other
/// exception (exit 1, marked internal).
int guarded_main(const char* tool, const std::function<int()>& body);

/// The folder of configs shipped with mocap: the install tree's share/mocap/configs beside the
/// running program, else the source tree's configs/ (running from a build tree).
std::filesystem::path config_dir();

}  // namespace mocap::pipeline
