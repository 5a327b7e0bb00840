# Tendon-finger node graph on the official ROS 2 Jazzy image.
#   docker build -f docker/Dockerfile -t tendon-finger .
#   docker run --rm tendon-finger make demo
# No Docker engine runs on the machines this project is developed on, so this file is not
# built in CI; its steps only call the same, tested scripts/setup.sh (with USE_SYSTEM_ROS=1,
# which takes ROS from /opt/ros/jazzy and everything else from requirements.txt).
FROM ros:jazzy-ros-base

ENV DEBIAN_FRONTEND=noninteractive \
    MUJOCO_GL=egl \
    USE_SYSTEM_ROS=1
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-venv python3-pip python3-colcon-common-extensions \
      libegl1 libgl1 make \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/tendon_finger
COPY . .
RUN rm -rf ros_ws/venv ros_ws/build ros_ws/install ros_ws/log \
 && bash scripts/setup.sh

CMD ["make", "demo"]
