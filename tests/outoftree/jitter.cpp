// An out-of-tree filter: reports the initial pose moved by seeded noise of `spread` metres.
#include <mocap/body_model.h>
#include <mocap/config.h>
#include <mocap/plugin.h>
#include <mocap/rng.h>

namespace {
class Jitter final : public mocap::Filter {
 public:
  explicit Jitter(const mocap::FilterSetup& s) : seed_(s.seed), spread_(s.options->get<double>("spread", 0.01)) {}
  void reset(const Eigen::VectorXd& q) override { pose_ = q; }
  mocap::Estimate step(const mocap::FrameContext& f) override {
    mocap::Rng rng(seed_, std::uint64_t(f.frame), 0, 0);
    mocap::Estimate e;
    e.pose = pose_;
    for (int i = 0; i < 3; ++i) e.pose[i] += spread_ * rng.normal();
    return e;
  }

 private:
  std::uint64_t seed_;
  double spread_;
  Eigen::VectorXd pose_;
};
}  // namespace
MOCAP_EXPORT_FILTER(Jitter, "jitter", "out-of-tree example: the initial pose plus seeded noise")
