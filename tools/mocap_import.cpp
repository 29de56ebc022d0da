// mocap-import: a runnable dataset folder from a real rig, its calibration file and its videos
// (docs/import.md).
//
//   mocap-import --calib Calib.qca.txt --video cam01.mp4 --video cam02.mp4 ... --out DIR
//                [--volume xmin,ymin,zmin,xmax,ymax,zmax] [--up z|y] [--offset N ...] [--frames N]
#include "mocap/pipeline/import.h"
#include "mocap/pipeline/tool_main.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

using namespace mocap;

int main(int argc, char** argv) {
  return pipeline::guarded_main("mocap-import", [&]() -> int {
    CLI::App app{"mocap-import: write a dataset folder from a rig's calibration file and its cameras' videos"};
    pipeline::ImportOptions o;
    std::string calib, out, up = "z";
    std::vector<double> volume;
    app.add_option("--calib", calib, "the rig's calibration: Qualisys .qca.txt or Pose2Sim/anipose Calib.toml")
        ->required();
    app.add_option("--video", o.videos, "a camera's video (or printf image pattern), once per camera")->required();
    app.add_option("--out", out, "the dataset folder to write (whole, or not at all)")->required();
    app.add_option("--volume", volume,
                   "the capture volume xmin,ymin,zmin,xmax,ymax,zmax in metres (default: estimated)")
        ->delimiter(',')
        ->expected(6);
    app.add_option("--up", up, "the calibration world's up axis")->check(CLI::IsMember({"z", "y"}));
    app.add_option("--voxel-size", o.voxel_size, "voxel size in metres (default 0.02)")->check(CLI::Range(0.001, 1.0));
    app.add_option("--offset", o.frame_offsets, "each video's first frame, in --video order (synchronisation)")
        ->check(CLI::Range(0, 100'000'000));
    app.add_option("--frames", o.frames, "frames to use (default: all that every camera has)")
        ->check(CLI::Range(1, 10'000'000));
    app.add_flag("--force", o.force, "replace an existing dataset folder");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? pipeline::kOk : pipeline::kUsage;
    }
    o.calibration = calib;
    o.out = out;
    o.up = up[0];
    if (volume.size() == 6) {
      o.volume_min = Eigen::Vector3d(volume[0], volume[1], volume[2]);
      o.volume_max = Eigen::Vector3d(volume[3], volume[4], volume[5]);
    }
    const pipeline::ImportSummary s = pipeline::import_rig(o);
    for (const auto& w : s.warnings) fmt::print(stderr, "mocap-import: warning: {}\n", w);
    fmt::print("mocap-import: wrote {}\n", (o.out / "dataset.toml").string());
    fmt::print("  cameras   {}, {} frames at {:g} fps\n", s.cameras.size(), s.frames, s.fps);
    for (std::size_t k = 0; k < s.cameras.size(); ++k) {
      const auto& c = s.cameras[k];
      fmt::print("    {:<8} {:>4} x {:<4} {:>6} frames  sees {:>3}% of the volume  calibration camera {}  {}\n", c.name,
                 c.width, c.height, c.frames, s.cameras_seeing_volume[k], c.calibration_camera, c.source);
    }
    fmt::print("  volume    [{:.2f}, {:.2f}, {:.2f}] to [{:.2f}, {:.2f}, {:.2f}] m ({}), voxels of {:g} m\n",
               s.volume_min.x(), s.volume_min.y(), s.volume_min.z(), s.volume_max.x(), s.volume_max.y(),
               s.volume_max.z(), s.volume_estimated ? "estimated from the cameras" : "given", o.voxel_size);
    fmt::print("  picture   {} (each camera's first frame, the volume drawn in)\n", (o.out / "rig.png").string());
    fmt::print("  next      mocap-run --dataset {} --filter hsapf\n", o.out.string());
    // What the Pose2Sim clip is tracked with (README, "Bring your own rig"): masks that disagree
    // carved with one camera's dissent allowed, box-like parts, and each estimate fitted to them.
    fmt::print(
        "            (footage without masks, 3 cameras or more: add --set carve.tolerance=1 --set "
        "body.calibrate_exponents=true --set refine.pose=true)\n");
    return pipeline::kOk;
  });
}
