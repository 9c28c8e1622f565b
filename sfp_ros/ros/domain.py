"""Pick a ROS_DOMAIN_ID that nothing else on this machine uses (localhost discovery).

A random id keeps parallel runs apart only by chance: a test run that shares its domain with
another run's bridge counts that bridge's joint states as its own (a 30 Hz check read 101 Hz).
This listens on each candidate domain for a moment and takes the first with no other node.

    python -m sfp_ros.ros.domain        # prints the id (scripts/env.sh exports it)
"""
from __future__ import annotations

import random
import sys
import time

FIRST, LAST = 1, 101  # higher ids reach the ephemeral port range
LISTEN = 1.5  # s a domain is listened on (a busy one showed its first node after 0.8 s)
PROBE = "sfp_domain_probe"  # this listener's node name, never counted as another run's


def nodes_on(domain_id: int, listen: float = LISTEN) -> list[str]:
    """Names of the nodes other than this probe seen on ``domain_id`` within ``listen`` s."""
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node(PROBE, context=context,
                                 start_parameter_services=False)
        deadline = time.monotonic() + listen
        others: list[str] = []
        while not others and time.monotonic() < deadline:
            time.sleep(0.05)
            others = [f"{ns.rstrip('/')}/{name}" for name, ns in
                      node.get_node_names_and_namespaces() if name != PROBE]
        node.destroy_node()
        return others
    finally:
        rclpy.try_shutdown(context=context)


def free_domain_id(rng: random.Random | None = None, tries: int = 8,
                   listen: float = LISTEN) -> int:
    """A random id in FIRST..LAST with no node on it; after ``tries`` busy ids, ValueError
    naming what was found (something is flooding the machine's domains)."""
    rng = rng or random.SystemRandom()
    busy = {}
    for domain_id in rng.sample(range(FIRST, LAST + 1), tries):
        others = nodes_on(domain_id, listen)
        if not others:
            return domain_id
        busy[domain_id] = others[:3]
    raise ValueError(f"no free ROS domain in {tries} tries: {busy}")


if __name__ == "__main__":
    try:
        print(free_domain_id())
    except ValueError as error:
        print(f"sfp_ros.ros.domain: {error}", file=sys.stderr)
        raise SystemExit(1)
