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


def pytest_collection_modifyitems(config, items):
    """Files with closed-loop runs first, then topic-level ones, then the rest (each file's
    tests together, in their order): scripts/test.sh's workers start on the long files and
    the short ones fill in around them, instead of one long file running on alone at the
    end."""
    rank = {}
    for item in items:
        kind = 0 if item.get_closest_marker('closed_loop') else \
            1 if item.get_closest_marker('topic') else 2
        rank[item.path] = min(rank.get(item.path, kind), kind)
    first = {}
    for index, item in enumerate(items):
        first.setdefault(item.path, index)
    items.sort(key=lambda item: (rank[item.path], first[item.path]))


def pytest_unconfigure(config):
    _SESSION_LEASE.release()
