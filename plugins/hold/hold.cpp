// hold: the zero-motion baseline tracker.
//
// It keeps the initial pose for every frame (what a tracker that never moves would report),
// optionally scoring it each frame so the run reports how well the held pose still explains
// the data. It is the floor every real tracker must beat in an evaluation, and the smallest
// complete example of a mocap filter plugin.
//
// Options ([filter] table of a run config):
//   score = true    score the held pose against each frame (1 likelihood evaluation a frame)
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/evaluator.h"
#include "mocap/plugin.h"
#include "mocap/error.h"

namespace {

class HoldFilter final : public mocap::Filter {
 public:
  explicit HoldFilter(const mocap::FilterSetup& setup)
      : body_(*setup.body), score_(setup.options->get<bool>("score", true)) {}

  void reset(const Eigen::VectorXd& initial_pose) override {
    body_.check_pose(initial_pose, "hold: initial pose");
    pose_ = body_.clamp(initial_pose);
  }

  void correct(const Eigen::VectorXd& pose) override {
    if (pose_.size() == 0) throw mocap::Error("correct() before reset()");
    body_.check_pose(pose, "hold: corrected pose");
    pose_ = body_.clamp(pose);
  }

  mocap::Estimate step(const mocap::FrameContext& frame) override {
    if (pose_.size() == 0) throw mocap::Error("step() before reset()");
    mocap::Estimate e;
    e.pose = pose_;
    if (score_ && frame.evaluator) {
      Eigen::VectorXd lw;
      frame.evaluator->evaluate(pose_, -1, lw);
      e.best_log_weight = lw[0];
      e.evaluations = 1;
    }
    return e;
  }

 private:
  const mocap::BodyModel& body_;
  bool score_;
  Eigen::VectorXd pose_;
};

}  // namespace

MOCAP_EXPORT_FILTER(HoldFilter, "hold", "zero-motion baseline: reports the initial pose every frame")
