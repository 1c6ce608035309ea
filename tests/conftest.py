"""Process-wide test environment: DDS stays on loopback, one domain per test process.

Under pytest-xdist (``./bringup_scripts/test`` runs two workers) every worker
gets its own domain: the controller's plus the worker's number, so tests that
run side by side never see each other's nodes.
"""

import os

from hypothesis import settings

# Hypothesis' per-example deadline (200 ms) is a wall-clock bound: on this shared 2-core
# machine it failed a property test for the machine's load (523 ms for one example while
# a graph suite ran beside it). Timing belongs in the benchmarks, so no test has one.
settings.register_profile("tablis", deadline=None)
settings.load_profile("tablis")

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


# The longest test files (the suite's --durations, a few minutes each on 2 cores), longest
# first: with several workers they start at once and the short tests fill in around them.
LONGEST_FIRST = (
    "test_bilateral.py",
    "test_bilateral_outage.py",
    "test_bilateral_unknown_step.py",
    "test_bilateral_contact.py",
    "test_unilateral.py",
    "test_bilateral_trust.py",
    "test_bilateral_kill.py",
    "test_bilateral_housework.py",
    "test_bilateral_carry.py",
    "test_unilateral_bad_input.py",
    "test_reproducible.py",
    "test_slave_scenarios.py",
)


def pytest_collection_modifyitems(config, items):
    """Long tests first, then the other graph runs, then the rest (see LONGEST_FIRST)."""

    def rank(item) -> tuple[int, int]:
        name = item.path.name
        if name in LONGEST_FIRST:
            return 0, LONGEST_FIRST.index(name)
        return (1, 0) if item.get_closest_marker("slow") else (2, 0)

    items.sort(key=rank)


# Modules whose tests all read one module-scoped graph run (a few minutes each): under
# xdist every worker that gets one of their tests would run the graph again, so each of
# these modules is handed out whole, to one worker.
SHARED_RUN_MODULES = (
    "test_bilateral_housework.py",
    "test_unilateral_bad_input.py",
    "test_reproducible.py",
)


def pytest_xdist_make_scheduler(config, log):
    """``--dist loadscope``: every test on its own, but SHARED_RUN_MODULES in one piece.

    (xdist's loadgroup marker would say the same, but pytest-xdist 3.8 implements it by
    rewriting item node ids, which pytest 9 no longer reads.)
    """
    if config.getvalue("dist") != "loadscope":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class SharedRunScopes(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            module = nodeid.split("::", 1)[0]
            return module if module.rsplit("/", 1)[-1] in SHARED_RUN_MODULES else nodeid

    return SharedRunScopes(config, log)
