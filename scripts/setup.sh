#!/usr/bin/env bash
# Set up navga3c on a fresh machine: a virtual environment in .venv with the package and its tools.
# Safe to run again: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-$(command -v python3.11 || command -v python3)}
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
    echo "setup: needs Python 3.11 (the pinned PyTorch wheel and Debian's ROS are built for it); got $("$PYTHON" -V)" >&2
    exit 1
fi
if ! .venv/bin/python -m pip --version >/dev/null 2>&1; then
    # none yet, or one that a stopped set-up left without pip: make it (again)
    "$PYTHON" -m venv --clear .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
# torch first, pinned, so that nothing else can pull a CUDA build.
.venv/bin/python -m pip install --quiet -c constraints.txt torch
.venv/bin/python -m pip install --quiet -c constraints.txt -e ".[dev,cluster,ros2]"

# ROS 1 from Debian (docs/ros.md): rospy is not on PyPI, so the Debian packages are installed (once; later runs
# only check) and their dist-packages folder is appended to the venv's path by a .pth file, after the venv's
# own packages, which therefore win over Debian's. python3-netifaces is needed by rosgraph but not declared.
ROS_PACKAGES="python3-rospy python3-rosmaster python3-std-msgs python3-sensor-msgs python3-geometry-msgs
  python3-nav-msgs python3-std-srvs python3-netifaces python3-rostopic python3-rosservice python3-rosnode python3-rosparam"
missing=""
for pkg in $ROS_PACKAGES; do
    dpkg-query -W -f='${db:Status-Abbrev}' "$pkg" 2>/dev/null | grep -q '^ii' || missing="$missing $pkg"
done
if [ -n "$missing" ]; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    echo "setup: installing Debian packages:$missing"
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo /usr/lib/python3/dist-packages >"$site/zz_debian_ros.pth"
.venv/bin/python -c 'import rospy, sensor_msgs.msg, nav_msgs.msg, std_srvs.srv' ||
    { echo "setup: the Debian ROS packages are installed but do not import in .venv" >&2; exit 1; }
echo "setup: done ($(.venv/bin/python -c 'import torch, mujoco; print("torch", torch.__version__, "mujoco", mujoco.__version__)'), ROS 1 from Debian)"
