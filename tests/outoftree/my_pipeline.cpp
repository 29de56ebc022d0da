// A third party's program that links mocap::pipeline: renders a small dataset with the
// library's generator, then runs the pipeline on it with the jitter plugin and a sink of its
// own (it counts frames and averages the carved volume), beside the standard outputs.
//
//   my_pipeline OUT_DIR PLUGIN.so
#include <mocap/log.h>
#include <mocap/pipeline/pipeline.h>
#include <mocap/pipeline/run_config.h>
#include <mocap/pipeline/synth.h>
#include <mocap/plugin_loader.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace {
class CountingSink final : public mocap::pipeline::Sink {
 public:
  void frame(const mocap::pipeline::FrameRecord& r) override {
    ++frames_;
    voxels_ += double(r.grid.count());
  }
  void finish(mocap::pipeline::RunSummary& s) override {
    std::printf("my sink: %d frames, %.0f voxels a frame, %zu cameras' IoU, %.1f frames/s\n", frames_,
                voxels_ / frames_, s.silhouette_iou.size(), s.frames_per_second());
  }

 private:
  int frames_ = 0;
  double voxels_ = 0;
};
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  const std::filesystem::path out = argv[1];
  try {
    mocap::pipeline::SynthOptions so;
    so.demo = true;
    so.frames = 4;
    so.voxel_size = 0.04;
    so.background_frames = 0;
    so.force = true;
    so.out = out / "dataset";
    mocap::pipeline::make_dataset(so, [](int, int) {});
    std::ofstream(out / "run.toml") << "[run]\nframes = 4\n[filter]\ntype = \"" << argv[2] << "\"\nspread = 0.01\n";
    const mocap::pipeline::RunConfig rc = mocap::pipeline::read_run_config(out / "run.toml");
    const mocap::Dataset ds = mocap::Dataset::load(so.out);
    const mocap::BodyModel body = mocap::BodyModel::load(*ds.body);
    const mocap::Shbm shbm = body.shbm();
    mocap::StderrLogger log;
    mocap::PluginLoader loader;
    mocap::FilterSetup setup;
    setup.body = &body;
    setup.shbm = &shbm;
    setup.options = &rc.filter_options;
    setup.seed = 1;
    setup.log = &log;
    auto filter = loader.create(rc.filter, setup);
    mocap::pipeline::Pipeline p(rc, ds, body, shbm, *filter, log);
    p.add_standard_sinks();
    p.add_sink(std::make_unique<CountingSink>());
    const std::atomic<bool> stop{false};
    const auto r = p.run(out / "run", stop);
    return r.frames_done == 4 && std::filesystem::exists(out / "run" / "motion.bvh") ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "my_pipeline: %s\n", e.what());
    return 1;
  }
}
