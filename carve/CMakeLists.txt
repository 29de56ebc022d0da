mocap_add_library(carve
  SOURCES src/carver.cpp src/components.cpp src/embree.cpp src/mesh.cpp src/reference.cpp src/segmentation.cpp
          src/reprojection.cpp src/silhouette.cpp
  PUBLIC mocap_core opencv_core opencv_video
  PRIVATE embree TBB::tbb fmt::fmt opencv_imgproc opencv_photo tinyobjloader::tinyobjloader)
