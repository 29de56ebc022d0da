# libmocap_pipeline: the run as a library. Stages (frame source -> segmentation -> carving ->
# tracking -> sinks), the run config, metrics.json, the outputs, the renderer, the dataset
# generator and the evaluation harness. The tools in tools/ are thin mains over it.
mocap_add_library(pipeline
  SOURCES src/eval.cpp src/frames.cpp src/import.cpp src/gltf_writer.cpp src/mask_noise.cpp src/outputs.cpp src/pipeline.cpp
          src/progress.cpp src/render.cpp src/run_config.cpp src/run_metrics.cpp src/scene.cpp src/session.cpp
          src/silhouette_fit.cpp src/sinks.cpp src/synth.cpp src/tool_main.cpp src/video.cpp
  FUZZED src/run_config.cpp src/run_metrics.cpp src/synth.cpp
  PUBLIC mocap_core mocap_likelihood mocap_carve opencv_core
  PRIVATE fmt::fmt nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF embree TBB::tbb opencv_imgproc opencv_imgcodecs opencv_videoio
          ${CMAKE_DL_LIBS})
target_compile_definitions(mocap_pipeline PRIVATE
  MOCAP_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  MOCAP_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/mocap/configs")
# mocap-eval across MPI ranks (docs/cluster.md); without MPI, run_suite_mpi() says so.
if(MOCAP_MPI)
  target_sources(mocap_pipeline PRIVATE src/eval_mpi.cpp)
  target_link_libraries(mocap_pipeline PRIVATE MPI::MPI_CXX)
else()
  target_sources(mocap_pipeline PRIVATE src/eval_nompi.cpp)
endif()
