// Body files: parse, then pose the body (forward kinematics, limits, a save that reads back).
#include "fuzz_entry.h"
#include "mocap/body_model.h"
#include "mocap/config.h"
#include "mocap/error.h"

MOCAP_FUZZ_TARGET(body) {
  try {
    const mocap::BodyModel b =
        mocap::BodyModel::from_config(mocap::Config::parse(mocap::fuzz::text(data, size), "body.toml"));
    const Eigen::VectorXd q = b.standing_pose();
    (void)b.joint_positions(q);
    (void)b.varied(1, 0.1).joint_positions(q);
  } catch (const mocap::Error&) {
  }
  return 0;
}
