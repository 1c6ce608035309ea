"""Process-wide test environment: DDS stays on loopback, one domain per test process."""

import os

# Hard network rule: DDS never leaves loopback from the host network, and test
# processes running side by side never see each other's nodes.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
if "TABLIS_TEST_DOMAIN_ID" not in os.environ:
    os.environ["TABLIS_TEST_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ["ROS_DOMAIN_ID"] = os.environ["TABLIS_TEST_DOMAIN_ID"]
