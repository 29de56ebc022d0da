// A well-formed plugin whose filter throws in its constructor and in step().
#include "mocap/plugin.h"
#include <stdexcept>
namespace {
class Throws final : public mocap::Filter {
 public:
  explicit Throws(const mocap::FilterSetup& s) {
    if (s.seed == 666) throw std::runtime_error("refusing seed 666");
  }
  void reset(const Eigen::VectorXd&) override {}
  mocap::Estimate step(const mocap::FrameContext&) override { throw std::runtime_error("step failed on purpose"); }
};
}  // namespace
MOCAP_EXPORT_FILTER(Throws, "throws_on_create", "throws on purpose")
