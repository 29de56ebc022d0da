// The Scalable Human Body Model (paper section 3): an ordered set of body models
// H0 ⊂ H1 ⊂ ... ⊂ H_{M-1}, each adding links (and so DoFs) to the one before.
//
// Every level works on the full state vector of the body; a level's variables are the DoFs
// of its links. `to_next` is the explicit mapping of a level's variables into the next
// level's (position of each of this level's DoFs among the next level's DoFs); since the
// models are nested, it is injective and the shared variables are exactly this level's.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace mocap {

class BodyModel;
class Config;

struct ShbmLevel {
  std::string name;
  std::vector<int> links;      // all links of this model (ascending)
  std::vector<int> new_links;  // the links it adds to the previous model
  std::vector<int> dofs;       // its variables: DoF indices of the full state (ascending)
  std::vector<int> new_dofs;   // those it adds
  std::vector<int> to_next;    // dofs[j] is the next level's dofs[to_next[j]]; empty for the last
};

class Shbm {
 public:
  Shbm() = default;
  /// From [[shbm]] tables, each with `name` and `adds` (link names). Checks nesting: every
  /// link appears once, a link's parent is in the same or an earlier level, and the last
  /// level holds the whole body.
  static Shbm from_config(const std::vector<Config>& levels, const BodyModel& body);
  /// A hierarchy file holding only [[shbm]] tables (e.g. configs/shbm/constructive.toml).
  static Shbm load(const std::filesystem::path& file, const BodyModel& body);
  /// One level holding the whole body (what SPF and APF use).
  static Shbm single(const BodyModel& body);

  int size() const { return int(levels_.size()); }
  const ShbmLevel& level(int i) const { return levels_.at(std::size_t(i)); }
  const std::vector<ShbmLevel>& levels() const { return levels_; }

 private:
  std::vector<ShbmLevel> levels_;
};

}  // namespace mocap
