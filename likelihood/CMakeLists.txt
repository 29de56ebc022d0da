mocap_add_library(likelihood
  SOURCES src/overlap_likelihood.cpp src/initial_pose.cpp src/posed_shape.cpp src/reference.cpp src/shape_fit.cpp src/span_rasterizer.cpp
  PUBLIC mocap_core
  PRIVATE fmt::fmt)
# errno is never read after math calls and no FP trap is enabled: without them sqrt and ceil
# vectorise. Neither changes a computed value.
target_compile_options(mocap_likelihood PRIVATE -fno-math-errno -fno-trapping-math)
