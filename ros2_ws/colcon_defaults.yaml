# colcon reads this file from the directory it runs in (colcon-defaults' workspace file):
#   cd ros2_ws && colcon build --symlink-install
# finds the packages through the `src` link (-> ../src) and builds them as the bootstrap
# (scripts/bootstrap.sh) does. build/, install/ and log/ are not versioned.
build:
  cmake-args:
    - -DBUILD_TESTING=OFF
