// mocap::Error: the one exception type for errors a user can cause (bad files, bad values).
// Messages name their source ("file:line:col: key 'x': what is wrong"). Thrown inside the
// libraries, caught at the boundaries: a tool's main() and the plugin edge.
#pragma once

#include <stdexcept>
#include <string>

namespace mocap {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace mocap
