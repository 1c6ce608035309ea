# TABLIS Teleop on the official ROS 2 Jazzy image (Ubuntu 24.04, apt
# ros-jazzy-* for rclpy and the messages); everything else comes from PyPI
# at the project's pinned versions via ./bringup_scripts/setup (system-ROS
# path). Build from the repository root:
#   docker build -f docker/Dockerfile -t tablis-teleop .
FROM ros:jazzy-ros-base

RUN apt-get update && apt-get install -y --no-install-recommends \
        ros-jazzy-common-interfaces \
        ros-jazzy-rosidl-default-generators \
        python3-venv python3-dev build-essential cmake \
        iproute2 iputils-ping \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/tablis
COPY bringup_scripts/ bringup_scripts/
COPY interfaces/ interfaces/
COPY src/ src/
COPY sim/ sim/
COPY config/ config/
COPY docker/entrypoint.sh docker/entrypoint.sh
RUN bash -c "source /opt/ros/jazzy/setup.bash && ./bringup_scripts/setup"

VOLUME ["/bags"]
ENTRYPOINT ["/opt/tablis/docker/entrypoint.sh"]
