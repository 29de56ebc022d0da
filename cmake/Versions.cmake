# Every dependency's minimum version, in one place. All come from Debian 12 packages.
set(MOCAP_EMBREE_MIN_VERSION      3.13)     # libembree-dev
set(MOCAP_TBB_MIN_VERSION         2021.5)   # libtbb-dev (oneTBB)
set(MOCAP_EIGEN_MIN_VERSION       3.4)      # libeigen3-dev
set(MOCAP_OPENCV_MIN_VERSION      4.6)      # libopencv-dev
set(MOCAP_FMT_MIN_VERSION         9.1)      # libfmt-dev
set(MOCAP_DOCTEST_MIN_VERSION     2.4)      # doctest-dev
set(MOCAP_TOMLPLUSPLUS_MIN_VERSION 3.3)     # libtomlplusplus-dev
set(MOCAP_NLOHMANN_JSON_MIN_VERSION 3.11) # nlohmann-json3-dev (the tools' JSON files)
set(MOCAP_TINYGLTF_MIN_VERSION 2.7)        # libtinygltf-dev (motion.glb; its package accepts 2.7.x only)
set(MOCAP_CLI11_MIN_VERSION       2.1)      # libcli11-dev
set(MOCAP_TINYOBJLOADER_MIN_VERSION 2.0)    # libtinyobjloader-dev (occluder meshes); its package reports "2rc10"
set(MOCAP_RANDOM123_MIN_VERSION   1.14)     # librandom123-dev (header only, counter-based RNG)

# scripts/setup.sh installs the Debian packages that provide them.
