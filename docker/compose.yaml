# Two containers standing in for the operator's PC (master) and the robot's
# PC (slave), on their own bridge network with the graph's host addresses.
#   ./bringup_scripts/teleop keygen link.key     # once: the link key both sides share
#   docker compose -f docker/compose.yaml up --build
#   TABLIS_GRAPH=delay_probe TABLIS_LINK=interference docker compose -f docker/compose.yaml up
name: tablis-teleop

x-common: &common
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: tablis-teleop:latest
  cap_add: [NET_ADMIN]          # tc netem in the entry point
  secrets: [link_key]           # /run/secrets/link_key (entrypoint.sh: --key)
  volumes:
    - bags:/bags
  environment: &env
    TABLIS_GRAPH: ${TABLIS_GRAPH:-delay_probe}
    TABLIS_MASTER_ADDR: 10.231.0.1
    TABLIS_SLAVE_ADDR: 10.231.0.2
    TABLIS_RECORD: ${TABLIS_RECORD:-}
    TABLIS_DURATION: ${TABLIS_DURATION:-}
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}

services:
  master:
    <<: *common
    environment:
      <<: *env
      TABLIS_HOST: master
    networks:
      teleop: {ipv4_address: 10.231.0.1}
  slave:
    <<: *common
    environment:
      <<: *env
      TABLIS_HOST: slave
      TABLIS_NETEM: ${TABLIS_LINK:-nominal}
    networks:
      teleop: {ipv4_address: 10.231.0.2}

networks:
  teleop:
    driver: bridge
    ipam:
      config:
        - subnet: 10.231.0.0/24

volumes:
  bags: {}

secrets:
  link_key:
    file: ${TABLIS_KEY_FILE:-../link.key}
