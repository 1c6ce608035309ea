"""Process-wide test environment: DDS stays on loopback, one domain per test process.

Under pytest-xdist (``./bringup_scripts/test`` runs two workers) every worker
gets its own domain: the controller's plus the worker's number, so tests that
run side by side never see each other's nodes.
"""

import os

# ROS allows domains 0..101 on Linux; 100 and 101 are left to tests that start
# a second graph of their own (the contact test's flat run).
_LAST_SHARED_DOMAIN = 99

# Hard network rule: DDS never leaves loopback from the host network, and test
# processes running side by side never see each other's nodes.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
if "TABLIS_TEST_DOMAIN_ID" not in os.environ:
    os.environ["TABLIS_TEST_DOMAIN_ID"] = str(1 + os.getpid() % 90)
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # "gw0", "gw1", ... or unset
_offset = int(_worker[2:]) + 1 if _worker.startswith("gw") else 0
_domain = (int(os.environ["TABLIS_TEST_DOMAIN_ID"]) - 1 + _offset) % _LAST_SHARED_DOMAIN + 1
os.environ["ROS_DOMAIN_ID"] = str(_domain)


def pytest_collection_modifyitems(config, items):
    """Graph runs first: with several workers the long ones start early and the short fill in."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
