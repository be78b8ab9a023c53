"""Every ROS process started under pytest keeps DDS on loopback, in a domain of its own
(docs/design.md, "Set-up and tests"): this pytest process leases one for its in-process tests."""

import os
import sys

# Test support (rigs, probes) lives outside the production packages, in test/support.
sys.path.insert(0, os.path.join(os.path.dirname(__file__), 'test', 'support'))

from hylos_bringup.ros_env import lease_domain_id  # noqa: E402

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ.setdefault('ROS_LOG_DIR', os.path.join(os.path.dirname(__file__), 'build', 'ros_log'))
_SESSION_LEASE = lease_domain_id()
os.environ['ROS_DOMAIN_ID'] = str(_SESSION_LEASE.domain_id)


def pytest_addoption(parser):
    parser.addoption('--long', action='store_true', default=False,
                     help='long variants: 10^4 fuzzed messages per input topic (test_fuzz)')


# Worker seconds of the longest files in the parallel run (2 workers on the 2-core
# machine, --durations=0, 2026-12-21): scripts/test.sh hands the files to its workers
# in this order, longest first, so that the short ones fill in at the end instead of one
# long file running on alone. Only the order depends on it: a file missing here (or a
# figure gone stale) costs time, never a test.
WORKER_SECONDS = {
    'test_scenarios_closed_loop.py': 301, 'test_scenarios_slopes.py': 266,
    'test_scenarios_curved.py': 185, 'test_scenarios_steps.py': 140,
    'test_signals.py': 138, 'test_faults.py': 126, 'test_scenarios_locomotion.py': 125,
    'test_teleop.py': 89, 'test_scenarios_stability.py': 104, 'test_inprocess.py': 58,
    'test_campaign.py': 54, 'test_visualization.py': 25, 'test_fuzz.py': 16,
}


def pytest_collection_modifyitems(config, items):
    """The files of WORKER_SECONDS first, longest first; then the other files with
    closed-loop runs, the topic-level ones and the rest (each file's tests together, in
    their order). scripts/test.sh keeps this order for its workers
    (``--no-loadscope-reorder``: pytest-xdist would otherwise order the files by their
    number of tests, which put a one-test two-minute file last)."""
    rank = {}
    for item in items:
        kind = 0 if item.get_closest_marker('closed_loop') else \
            1 if item.get_closest_marker('topic') else 2
        rank[item.path] = min(rank.get(item.path, kind), kind)
    first = {}
    for index, item in enumerate(items):
        first.setdefault(item.path, index)
    items.sort(key=lambda item: (-WORKER_SECONDS.get(item.path.name, 0), rank[item.path],
                                 first[item.path]))


def pytest_unconfigure(config):
    _SESSION_LEASE.release()
