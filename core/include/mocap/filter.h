// The tracker interface. A tracker (SPF, APF, HS-APF, or yours) derives from mocap::Filter,
// and is exported from a plugin with MOCAP_EXPORT_FILTER (mocap/plugin.h).
//
// Per frame the host binds the evaluator to that frame's voxel grid and calls step(); the
// filter draws its random numbers from mocap::Rng keyed by (setup.seed, frame, stage,
// particle) and scores particles only through the evaluator.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>

namespace mocap {

class BodyModel;
class Config;
class Logger;
class ParticleEvaluator;
class Shbm;

/// What a filter is created with. The pointers outlive the filter.
struct FilterSetup {
  const BodyModel* body = nullptr;
  const Shbm* shbm = nullptr;       // the hierarchy in use (HS-APF uses it; others may ignore it)
  const Config* options = nullptr;  // the run config's [filter] table; read keys with get<T>()
  std::uint64_t seed = 0;
  Logger* log = nullptr;
};

struct FrameContext {
  int frame = 0;
  ParticleEvaluator* evaluator = nullptr;  // bound to this frame's data
  // The same frame at twice the voxel size, or null. The host sets it when the run asks for
  // coarse-to-fine scoring ([likelihood] coarse_to_fine); a filter may score its early,
  // broad annealing layers there (8x fewer voxels) and must score the frame's last layer, the
  // one its estimate comes from, with `evaluator`.
  ParticleEvaluator* coarse = nullptr;
  /// `coarse` where there is one and the layer is not the frame's last, else `evaluator`.
  ParticleEvaluator* for_layer(bool last_layer) const { return coarse && !last_layer ? coarse : evaluator; }
};

struct Estimate {
  Eigen::VectorXd pose;          // the state estimate X_t
  std::int64_t evaluations = 0;  // likelihood evaluations spent on this frame
  double best_log_weight = 0;    // log w of the best particle (of the most detailed model)
  bool degenerate = false;       // every weight vanished; the filter recovered (see note)
  int limbs_moved = 0;           // limbs the limb search (mocap/particles.h) moved this frame
  std::string note;              // anything the user should hear about this frame
};

class Filter {
 public:
  virtual ~Filter() = default;
  /// Start (or restart) from this pose: spread the particles around it.
  virtual void reset(const Eigen::VectorXd& initial_pose) = 0;
  /// Filter one frame.
  virtual Estimate step(const FrameContext& frame) = 0;
  /// After step(): the host moved the frame's estimate to `pose` (the [refine] feedback, a fit
  /// of the estimate to the masks). The next frame goes on from there. By default the filter
  /// starts again around it; the shipped trackers move their particles by the correction
  /// instead (mocap::shift_particles), keeping their spread and their motion model's velocity.
  virtual void correct(const Eigen::VectorXd& pose) { reset(pose); }
};

}  // namespace mocap
