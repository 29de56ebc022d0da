#include "mocap/shbm.h"

#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"

#include <fmt/format.h>

#include <algorithm>

namespace mocap {

namespace {

void finish(std::vector<ShbmLevel>& levels, const BodyModel& body) {
  std::vector<int> links;
  for (auto& lv : levels) {
    links.insert(links.end(), lv.new_links.begin(), lv.new_links.end());
    std::sort(links.begin(), links.end());
    lv.links = links;
    lv.dofs.clear();
    lv.new_dofs.clear();
    for (int l : lv.links)
      for (int d : body.links()[std::size_t(l)].dofs) lv.dofs.push_back(d);
    for (int l : lv.new_links)
      for (int d : body.links()[std::size_t(l)].dofs) lv.new_dofs.push_back(d);
    std::sort(lv.dofs.begin(), lv.dofs.end());
    std::sort(lv.new_dofs.begin(), lv.new_dofs.end());
  }
  for (std::size_t i = 0; i + 1 < levels.size(); ++i) {
    auto& lv = levels[i];
    const auto& next = levels[i + 1].dofs;
    lv.to_next.clear();
    for (int d : lv.dofs) lv.to_next.push_back(int(std::lower_bound(next.begin(), next.end(), d) - next.begin()));
  }
  levels.back().to_next.clear();
}

}  // namespace

Shbm Shbm::from_config(const std::vector<Config>& tables, const BodyModel& body) {
  Shbm s;
  std::vector<int> level_of(std::size_t(body.link_count()), -1);
  for (std::size_t i = 0; i < tables.size(); ++i) {
    const Config& t = tables[i];
    ShbmLevel lv;
    lv.name = t.get<std::string>("name", fmt::format("H{}", i));
    const auto adds = t.require<std::vector<std::string>>("adds");
    if (adds.empty()) t.fail("adds", "a level must add at least one link");
    for (const auto& name : adds) {
      const int l = body.link_index(name);
      if (l < 0) t.fail("adds", fmt::format("'{}' is not a link of body '{}'", name, body.name()));
      if (level_of[std::size_t(l)] >= 0)
        t.fail("adds", fmt::format("link '{}' is already in level {}", name, level_of[std::size_t(l)]));
      level_of[std::size_t(l)] = int(i);
      lv.new_links.push_back(l);
    }
    s.levels_.push_back(std::move(lv));
  }
  for (int l = 0; l < body.link_count(); ++l) {
    const auto& link = body.links()[std::size_t(l)];
    if (level_of[std::size_t(l)] < 0)
      tables.back().fail("adds",
                         fmt::format("link '{}' is in no level: the last model must hold the whole body", link.name));
    if (link.parent >= 0 && level_of[std::size_t(link.parent)] > level_of[std::size_t(l)])
      tables[std::size_t(level_of[std::size_t(l)])].fail(
          "adds", fmt::format("link '{}' comes before its parent '{}': the models would not be nested", link.name,
                              body.links()[std::size_t(link.parent)].name));
  }
  finish(s.levels_, body);
  return s;
}

Shbm Shbm::load(const std::filesystem::path& file, const BodyModel& body) {
  const Config c = Config::load(file);
  const auto t = c.tables("shbm");
  if (t.empty()) c.fail("shbm", "a hierarchy file needs [[shbm]] levels");
  Shbm s = from_config(t, body);
  c.check_unused();
  return s;
}

Shbm Shbm::single(const BodyModel& body) {
  Shbm s;
  ShbmLevel lv;
  lv.name = "full";
  for (int l = 0; l < body.link_count(); ++l) lv.new_links.push_back(l);
  s.levels_.push_back(std::move(lv));
  finish(s.levels_, body);
  return s;
}

}  // namespace mocap
