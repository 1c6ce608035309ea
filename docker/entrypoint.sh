#!/usr/bin/env bash
# Container entry point: optionally shape this container's link with tc
# netem, then run this host's half of the graph with the orchestrator.
#
# Environment:
#   TABLIS_HOST         graph host this container is (master | slave)       [required]
#   TABLIS_GRAPH        graph name in config/graphs                          [delay_probe]
#   TABLIS_MASTER_ADDR  IPv4 of the master container / machine               [10.231.0.1]
#   TABLIS_SLAVE_ADDR   IPv4 of the slave container / machine                [10.231.0.2]
#   TABLIS_NETEM        link profile to apply on TABLIS_NETEM_IFACE (empty: none)
#   TABLIS_NETEM_IFACE  interface for the profile                            [eth0]
#   TABLIS_RECORD       bag name under /bags (empty: no recording)
#   TABLIS_DURATION     run length in s (empty: until stopped)
#   TABLIS_KEY          the link key both containers share (teleop keygen)   [/run/secrets/link_key]
#   ROS_DOMAIN_ID       DDS domain                                           [0]
# Extra arguments are passed to `teleop run`.
set -euo pipefail
source /opt/ros/jazzy/setup.bash
cd /opt/tablis

: "${TABLIS_HOST:?set TABLIS_HOST to master or slave}"
GRAPH="${TABLIS_GRAPH:-delay_probe}"
ARGS=(run --graph "$GRAPH" --only-host "$TABLIS_HOST"
      --address "master=${TABLIS_MASTER_ADDR:-10.231.0.1}"
      --address "slave=${TABLIS_SLAVE_ADDR:-10.231.0.2}"
      --key "${TABLIS_KEY:-/run/secrets/link_key}")
if [[ -n "${TABLIS_RECORD:-}" ]]; then ARGS+=(--record "/bags/${TABLIS_RECORD}-${TABLIS_HOST}"); fi
if [[ -n "${TABLIS_DURATION:-}" ]]; then ARGS+=(--duration "$TABLIS_DURATION"); fi

if [[ -n "${TABLIS_NETEM:-}" ]]; then
  # netem shapes egress only: on the slave it delays slave -> master traffic.
  .venv/bin/python -m tablis_teleop.orchestrator.tc_netem "${TABLIS_NETEM_IFACE:-eth0}" \
    "$TABLIS_NETEM" --direction reverse --allow-partial
fi
exec ./bringup_scripts/teleop "${ARGS[@]}" "$@"
